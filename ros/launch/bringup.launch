<!-- keepout at a real dVRK console, in one launch: keepout_node with your config; optionally the
     guard (when this PC is also the dVRK's), stereo_image_proc to turn the endoscope's rectified
     pair into /stereo/points2, and the two AR overlays in image_view windows, one for each of the
     console's eyes (drag each onto its eye's display and make it full-screen).
       roslaunch keepout bringup.launch config:=/path/to/keepout.yaml
         [guard:=true] [stereo_proc:=true camera:=/jhu_daVinci] [overlays:=true]
     `camera` is the namespace of the endoscope's left/ and right/ topics: /stereo for
     stereo_image_proc's own names, or a dvrk_video rig's name (e.g. /jhu_daVinci). With
     stereo_proc:=true, stereo_image_proc runs in that namespace and its points2 is what the node
     reads; image_view and stereo_image_proc come from Debian's ros-image-view and
     ros-stereo-image-proc. A dry run first: dry_run: true in the config. -->
<launch>
  <arg name="config"/>
  <arg name="guard" default="false"/>
  <arg name="stereo_proc" default="false"/>
  <arg name="camera" default="/stereo"/>
  <arg name="overlays" default="false"/>
  <arg name="output" default="screen"/>

  <node if="$(arg stereo_proc)" pkg="stereo_image_proc" type="stereo_image_proc"
        name="stereo_image_proc" ns="$(arg camera)" output="$(arg output)"/>

  <!-- the config by its path, so that a relative frames.registration is its neighbour -->
  <node pkg="keepout" type="keepout_node" name="keepout" output="$(arg output)" required="true"
        args="--config $(arg config)">
    <!-- the endoscope's topics in `camera`'s namespace -->
    <remap from="/stereo/points2" to="$(arg camera)/points2"/>
    <remap from="/stereo/left/camera_info" to="$(arg camera)/left/camera_info"/>
    <remap from="/stereo/right/camera_info" to="$(arg camera)/right/camera_info"/>
    <remap from="/stereo/left/image_rect" to="$(arg camera)/left/image_rect"/>
    <remap from="/stereo/right/image_rect" to="$(arg camera)/right/image_rect"/>
  </node>

  <node if="$(arg guard)" pkg="keepout" type="keepout_guard" name="keepout_guard"
        output="$(arg output)" required="true" args="--config $(arg config)"/>

  <group if="$(arg overlays)">
    <node pkg="image_view" type="image_view" name="keepout_left_eye">
      <remap from="image" to="/keepout/overlay/left/image_raw"/>
      <param name="window_name" value="keepout: left eye"/>
      <param name="autosize" value="true"/>
    </node>
    <node pkg="image_view" type="image_view" name="keepout_right_eye">
      <remap from="image" to="/keepout/overlay/right/image_raw"/>
      <param name="window_name" value="keepout: right eye"/>
      <param name="autosize" value="true"/>
    </node>
  </group>
</launch>
