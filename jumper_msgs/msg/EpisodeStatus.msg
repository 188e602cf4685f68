# What the simulator knows about the running episode (jumper_sim sim_node).
std_msgs/Header header

string terrain_type                # terrain kind name as jumper_sim.terrain.make_terrain takes it
uint8 level                        # terrain difficulty level, 0 (easiest) .. 9
uint32 seed                        # seed the terrain and the start state were drawn with
float64 sim_time                   # s, simulated time since the episode started
float64 distance_to_goal           # m, horizontal distance from the base to the goal; NaN if the terrain has no goal

# Why the episode ended; TERMINATION_NONE while it runs.
uint8 TERMINATION_NONE = 0
uint8 TERMINATION_FALL = 1               # base too low or tilted past the limit
uint8 TERMINATION_FORBIDDEN_CONTACT = 2  # a body but the stance foot (stance_leg_may_touch: leg) touched ground
uint8 TERMINATION_OUT_OF_BOUNDS = 3      # the base left the terrain
uint8 TERMINATION_GOAL_REACHED = 4      # the base came within the goal radius (goal-reaching terrains)
uint8 TERMINATION_TIME_OUT = 5          # the episode ran its full length
uint8 termination                       # one of TERMINATION_*
string termination_reason               # why it ended, e.g. "ground contact of FL_calf"; empty while it runs

uint32 episode_index               # episodes since the node started, counting from 0

# Feet on the ground, in leg order FR, FL, RR, RL (jumper_sim.robot.LEG_NAMES): contact of the foot sphere with the
# terrain in the last physics step before this message.
bool[4] foot_contact               # true: that foot touched the ground
