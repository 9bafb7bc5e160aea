<!-- keepout_node's task mode: the virtual partial nephrectomy at a dVRK console, one trial per
     run (see config/task.yaml). Each finished trial's row is appended to `record`.
       roslaunch keepout task.launch participant:=3 modality:=constrained repetition:=1 \
           order:=2 record:=$HOME/trials.csv
     `keepout protocol participant` prints a participant's whole protocol as these commands. -->
<launch>
  <arg name="config" default="$(find keepout)/config/task.yaml"/>
  <arg name="participant" default="1"/>
  <arg name="modality" default="constrained"/>
  <arg name="repetition" default="1"/>
  <arg name="order" default="0"/>
  <arg name="training" default="false"/>
  <arg name="time_limit_s" default="120"/>
  <arg name="record" default="$(env HOME)/keepout_trials.csv"/>
  <arg name="output" default="screen"/>
  <node pkg="keepout" type="keepout_node" name="keepout" output="$(arg output)" required="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="trial/participant" type="str" value="$(arg participant)"/>
    <param name="trial/modality" type="str" value="$(arg modality)"/>
    <param name="trial/repetition" type="int" value="$(arg repetition)"/>
    <param name="trial/order" type="int" value="$(arg order)"/>
    <param name="trial/training" type="bool" value="$(arg training)"/>
    <param name="trial/time_limit_s" type="double" value="$(arg time_limit_s)"/>
    <param name="trial/record" type="str" value="$(arg record)"/>
  </node>
</launch>
