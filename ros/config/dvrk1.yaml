# keepout_node on dVRK 1.x (/dvrk/... topics, set_wrench_body takes geometry_msgs/Wrench).
# Everything not set here keeps the defaults documented in dvrk2.yaml.
profile: dvrk1
mtm: MTMR
psm: PSM1
wrench_type: Wrench
