# keepout_node's task mode: the thesis's experiment at a dVRK console (section 4.1, Fig. 4.4).
# The virtual partial nephrectomy stands in for the camera and the PSM: the MTM teleoperates a
# virtual tool (frames.motion_scale; the clutch pedal; pointer mode holds the tool), the node
# publishes both eyes' overlays of the virtual endoscope on /keepout/overlay/{left,right}/image_raw
# (show them in the console's eyepieces), the force goes to the MTM directly (/MTMR/body/servo_cf,
# with gravity compensation), and each finished trial's row is appended to trial.record, which
# `keepout analyze --trials FILE` reads.
#
# The dVRK's own teleoperation must stay off (no PSM moves): power the MTM, not the
# teleoperation. Start one trial per run:
#   roslaunch keepout task.launch participant:=3 modality:=constrained repetition:=1 \
#       record:=$HOME/trials.csv
# `keepout protocol --participant 3` prints the thesis's protocol as those commands, in a
# seeded random order.
profile: dvrk2
mtm: MTMR
psm: PSM1          # names the topics only: the task mode takes no PSM
task: nephrectomy
trial:
  record: trials.csv       # beside this file when given with --config; task.launch sets it
  participant: 1
  modality: constrained    # or unconstrained (no safety area: the pointer pedal does nothing)
  repetition: 1
  order: 0                 # the trial's place in the protocol (0: none)
  training: false          # a training trial writes no row
  time_limit_s: 120        # then the trial ends, not completed
  # kidney: kidney.stl     # organ meshes instead of the built-in scene (tumour:, arteries:,
  #                        # scale: metres per file unit, 0 to guess)
