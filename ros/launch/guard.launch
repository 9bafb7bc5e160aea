<!-- keepout_guard, for the dVRK's own PC: it relays keepout_node's wrench to the MTM and sends
     one zero wrench when that stream stops for 10 ms (a network cut, a hang, a SIGKILL of the
     node). Give it the same config file as the node (guard: true in it):
       roslaunch keepout guard.launch config:=/path/to/keepout.yaml -->
<launch>
  <arg name="config"/>
  <arg name="output" default="screen"/>
  <node pkg="keepout" type="keepout_guard" name="keepout_guard" output="$(arg output)"
        required="true" args="--config $(arg config)"/>
</launch>
