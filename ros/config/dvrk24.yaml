# keepout_node on dVRK 2.4 (dvrk_system; CRTK arm topics as 2.2). The console publishes its
# clutch and camera pedals as /console/clutch and /console/camera (and /console/operator_present:
# the head sensor, or, on a console without one, the COAG pedal held as the deadman switch). Raw
# pedals exist only when dvrk_system runs with -K (read-only IO topics, under /IO/<IO name>/), so
# the pointer-mode pedal's topic must be named here: check it with `rostopic list | grep -i IO/`.
# Everything not set here keeps the defaults documented in dvrk2.yaml.
profile: dvrk24
mtm: MTMR
psm: PSM1
topics:
  coag: /IO/IO1/bicoag    # the pointer-mode pedal (here BICOAG); an example: check the name
