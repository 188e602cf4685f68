# State of the controller node (jumper_policy controller), published at a low rate and on every change.
std_msgs/Header header

# Operating mode. SetMode.srv takes the same names in lower case ("passive", "stand", "policy", "damping").
uint8 MODE_PASSIVE = 0             # zero gains, zero torque: the robot is limp
uint8 MODE_STAND = 1               # PD to the default (home) pose
uint8 MODE_POLICY = 2              # the loaded policy drives the joint targets
uint8 MODE_DAMPING = 3             # kp = 0, damping only: the safe state a safety trip falls back to
uint8 mode                         # one of MODE_*

string last_trip_reason            # human-readable cause of the last safety trip; empty if none since start
uint32 trip_count                  # safety trips since start

string policy_id                   # id of the loaded policy (its card.json id); empty if none is loaded
int8 stage                         # curriculum stage of the loaded policy (0..3); -1 if none is loaded

float32 tick_period_ms             # ms, measured period between the last two control ticks
float32 tick_compute_us            # us, compute time of the last control tick (observation + inference + command)
uint32 clamp_count                 # control ticks since start whose action was clipped to the action limit
