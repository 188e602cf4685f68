# Per-joint PD command, what a real motor driver (e.g. Unitree LowCmd) takes.
# The receiver applies, per joint and at its own (physics) rate:
#   tau = clip(kp * (position - q) + kd * (velocity - dq) + effort, -torque_limit, +torque_limit)
# All arrays have len(joint_names) entries, in the order of joint_names
# (the stack sends the Unitree SDK motor order, docs/DESIGN.md "Robot conventions").
#
# header.stamp: the time the command was computed.
std_msgs/Header header

string[] joint_names               # e.g. "FR_hip_joint"
float64[] position                 # rad, joint position target q*
float64[] velocity                 # rad/s, joint velocity target dq*
float64[] kp                       # N*m/rad, position gain (0 disables the position term)
float64[] kd                       # N*m*s/rad, velocity gain (damping)
float64[] effort                   # N*m, feed-forward torque tau_ff
