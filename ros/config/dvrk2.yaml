# keepout_node configuration: dVRK 2.x (CRTK topics). Every key is optional; what is left out
# keeps the built-in default shown here. Unknown keys are refused (a typo must not silently keep
# a default). Load it with `keepout_node --config ros/config/dvrk2.yaml`, or through
# `roslaunch keepout keepout.launch config:=...`.
profile: dvrk2            # dvrk2 (CRTK names) or dvrk1 (/dvrk/... names)
mtm: MTMR                 # the master that draws and feels the force: MTMR or MTML
psm: PSM1                 # the tool the safety area protects against: PSM1, PSM2, PSM3
# arms: [{mtm: MTMR, psm: PSM1}, {mtm: MTML, psm: PSM2}]  # both arms, instead of mtm and psm:
#                         # each pair has its own watchdog, jaws and force in the one loop; the
#                         # second's topics come from its names (arms[1].topics overrides them),
#                         # its frames from arms[1].frames (a registration is per PSM; identity
#                         # and psm_in_camera serve both); its master takes the pointer with a
#                         # squeeze of its gripper in pointer mode
pose_type: PoseStamped    # dVRK 2.2: PoseStamped; dVRK 2.0 and 2.1: TransformStamped
wrench_type: WrenchStamped
through_teleop: true      # the force goes to /MTMR_PSM1/following/mtm/body/servo_cf (the
                          # teleoperation adds it while following; default from dVRK 2.2 on);
                          # false: to /MTMR/body/servo_cf (the default with TransformStamped)
teleop_pause: true        # pointer mode pauses the teleoperation (if it was enabled), so that
                          # drawing neither moves the PSM nor closes its jaws
input: cloud              # cloud (topics.cloud) or stereo (rectified images, matched per lasso)
stereo:                   # input: stereo only
  num_disparities: 64
  block_size: 5
  half_resolution: false  # true: match at half resolution (about 3x faster, twice the error)
tracker:                  # each area follows the tissue it was drawn on
  follow_tissue: false    # true: tracked in topics.left_image, rebuilt from each new cloud
  hold_s: 0.5             # a lost area keeps its last volume this long, then its force fades out
  rigid: true             # cloud input: each frame moves the areas by the tissue's rigid motion
                          # at once (frame to loop in ~10 ms), and the rebuild follows
  model: local            # local (an affine fit per lasso vertex), affine or similarity

topics:                   # leave empty (or out) for the profile's names
  mtm_pose: ""            # /MTMR/measured_cp
  gripper: ""             # /MTMR/gripper/measured_js (sensor_msgs/JointState, position[0], rad)
  clutch: ""              # /footpedals/clutch (sensor_msgs/Joy): freezes the pointer
  coag: ""                # /footpedals/coag: a press enters (or leaves) pointer mode
  camera_pedal: ""        # /footpedals/camera: a double tap clears the safety area
  psm_pose: ""            # /PSM1/measured_cp
  ecm_pose: ""            # /ECM/measured_cp: the camera's pose, which the area follows
                          # (frames.track_camera) or, if not, whose motion clears it (none: no ECM)
  wrench: ""              # /MTMR_PSM1/following/mtm/body/servo_cf (through_teleop: false:
                          # /MTMR/body/servo_cf)
  wrench_orientation_absolute: ""  # /MTMR/body/set_cf_orientation_absolute (sent once: true)
  master_state: ""        # /MTMR/operating_state (crtk_msgs): no wrench unless ENABLED, homed
  following: ""           # through teleop: /MTMR_PSM1/following (std_msgs/Bool); else none
  gravity_compensation: ""  # not through teleop: /MTMR/use_gravity_compensation (sent once: true)
  teleop_enable: ""       # /console/teleop/enable (std_msgs/Bool): pointer mode pauses it
  teleop_enabled: ""      # /console/teleop/enabled: whether there is a teleoperation to pause
                          # (any of these five: none to switch it off)
  cloud: /stereo/points2  # organised sensor_msgs/PointCloud2, left rectified camera frame
  camera_info: /stereo/left/camera_info
  left_image: ""          # e.g. /stereo/left/image_rect_color: the left AR overlay
                          # (input: stereo: /stereo/left/image_rect, the matcher's input too)
  right_image: ""         # e.g. /stereo/right/image_rect_color (stereo: /stereo/right/image_rect)
  right_camera_info: ""   # e.g. /stereo/right/camera_info (the right overlay; stereo's baseline)
  state: /keepout/state
  distance: /keepout/distance
  volume: /keepout/volume
  overlay_left: /keepout/overlay/left/image_raw
  overlay_right: /keepout/overlay/right/image_raw

frames:
  # Where the PSM's poses are, relative to the camera: the node does not start until one of
  # these four is set (identity frames on a real dVRK put the tool in the wrong place).
  #  registration: PSM1-registration-open-cv.json  # dvrk_camera_registration's output (or its
  #                          # -dVRK.json), applied by keepout to PSM poses in the RCM frame;
  #                          # a relative path is taken from this file's folder
  #  registration_convention: open-cv   # open-cv or dVRK, when the file's name does not say
  #  psm_in_camera: true     # the dVRK already reports the PSM in its camera frame (SUJ, or the
  #                          # registration pasted as the PSM's base-frame): x and y negated
  #  X_CP: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]  # p_C = X_CP p_P, row-major, m
  #  identity: true          # simulators and tests: PSM poses already in the camera frame
  left_lens_m: [0, 0, 0]    # the left lens (the cloud's frame) in the registration's camera
                            # frame (OpenCV axes, m): e.g. [-0.0025, 0, 0] for an ECM-tip frame
                            # midway between lenses 5 mm apart
  # v_M = R_MC v_C: the camera frame to the frame of the MTM's poses and forces (3x3,
  # row-major). A dVRK console's HRSV (x to the operator's left, y up, z away from the operator)
  # against an upright camera image: diag(-1, -1, 1).
  R_MC: [-1, 0, 0,
          0, -1, 0,
          0, 0, 1]
  motion_scale: 0.2       # the teleoperation's scale: tool motion per master motion
  # track_camera: true      # the area follows the camera (default: with psm_in_camera and an
  #                         # ECM pose): the PSM's poses come in the ECM tip's frame, which the
  #                         # ECM carries (an SUJ); the volume stays on the anatomy by the ECM's
  #                         # pose. false for a PSM base-frame pasted from a fixed registration

pointer:
  gripper_close_below_rad: 0.25   # the gripper counts as closed below this (0 < x < 0.8)
  gripper_open_above_rad: 0.45    # ... and open again above this (hysteresis)
  workspace: [-0.36, -0.04, -0.03, 0.16]  # x min, x max, y min, y max of the MTM (m, HRSV) ->
                          # the image: the thesis's right-MTM ranges with x mirrored (MTML:
                          # [-0.10, 0.22, -0.03, 0.16], its default with mtm: MTML)
  x_left: true            # +x moves the pointer left (HRSV: x to the operator's left)
  y_up: true              # +y moves the pointer up
  min_vertex_spacing_px: 2.0
  double_tap_s: 0.5       # two camera-pedal presses within this clear an area: the one the
                          # pointer is inside (pointer mode), else the newest
  long_press_s: 1.0       # the camera pedal held this long, the camera still, clears them all
  max_areas: 8            # each lasso adds an area, up to this many (1: each replaces the last)
  camera_pedal_clears: true   # an area that does not follow the camera: one press clears it
                          # (the camera pedal moves the ECM); default false with
                          # frames.registration (a fixed camera). A followed area is cleared
                          # by a press only when no fresh ECM pose arrives.
  camera_motion_m: 0.001  # not followed: the ECM moving more than this (or turning more than
  camera_motion_deg: 0.5  # camera_motion_deg) since the lasso closed clears the area; followed:
                          # a lasso is refused if the camera moved this much while drawn
  max_cloud_age_s: 1.0    # a lasso closed on an older cloud is refused
  build_threads: 2

haptics:                  # thesis eq. 3.2
  rate_hz: 1000
  kp: 1000                # N/m
  kd: 10                  # N s/m
  max_force: 4            # N
  margin_m: 0.0
  thickness_m: 0.020      # the keep-out solid reaches this far behind the drawn surface
  pixel_step: 1           # its surface takes every n-th pixel: 2 builds it about 4x sooner, the
                          # outline then within 2 pixels of the lasso (README: keep-out solid)
  jaw_length_m: 0.010     # the jaws, from the tip towards the wrist, are kept out (a capsule)
  tool_radius_m: 0.0      # the instrument's radius (e.g. 0.004 for an 8 mm instrument)
  max_pose_age_s: 0.025   # an older PSM pose is stale: the force is zero until 3 fresh poses
  max_camera_pose_age_s: 0.1  # following the camera: an older ECM pose gives zero force
  rearm_samples: 3
  ramp_s: 0.2             # a new safety area fades in over this
  velocity_cutoff_hz: 30
  passivity: true
  tick_on_pose: true      # a PSM pose wakes the loop for a tick at once (and the 1 kHz clock ticks on)
  realtime: true          # ask for SCHED_FIFO (needs rtprio; runs without it)
  master_max_age_s: 0.025

publish:
  distance_rate_hz: 100
  marker_rate_hz: 10
  overlay_full_scale_m: 0.01   # green at 10 mm and beyond, red at contact
