std_msgs/Header header          # stamp: when the command was made (ROS time); frame_id: free
uint64 step                     # the `step` of the state this command answers (0: not known)
float64 force                   # [N] force between the masses: +force on the body, -force on the wheel
float64 damping                 # [N s/m] damping coefficient for a controllable damper
