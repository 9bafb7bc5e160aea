<!-- keepout on a da Vinci Research Kit. The config's settings go onto the parameter server under
     the node's private namespace; the node reads them from there.
       roslaunch keepout keepout.launch                       (dVRK 2.x, MTMR + PSM1)
       roslaunch keepout keepout.launch config:=/path/to/dvrk1.yaml
     (put build/ros_package on ROS_PACKAGE_PATH first; see README "Running on a dVRK") -->
<launch>
  <arg name="config" default="$(find keepout)/config/dvrk2.yaml"/>
  <arg name="output" default="screen"/>
  <node pkg="keepout" type="keepout_node" name="keepout" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
  </node>
</launch>
