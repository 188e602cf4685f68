# Terrain heights on a grid around the robot, as the policy observes them (docs/DESIGN.md, "Heightmaps").
#
# header.frame_id: the robot's yaw-aligned base frame (x forward, y left, z up; roll and pitch removed).
# header.stamp: the (sim) time the heights were sampled.
std_msgs/Header header

# Which grid this is.
uint8 REGION_BODY = 0              # grid centred at the base
uint8 REGION_FOOT = 1              # grid centred at the designated stance foot
uint8 region                       # one of REGION_*

# Grid geometry. Sample (r, c), 0 <= r < rows, 0 <= c < cols, lies in the yaw-aligned base frame at
#   origin.position + ((r - (rows - 1) / 2) * resolution, (c - (cols - 1) / 2) * resolution, 0)
# i.e. rows advance along +x (forward), columns along +y (left), and origin is the grid centre.
uint32 rows                        # number of samples along x
uint32 cols                        # number of samples along y
float32 resolution                 # m, spacing between neighbouring samples (same along x and y)
geometry_msgs/Pose origin          # pose of the grid centre relative to the yaw-aligned base frame (m); yaw-aligned,
                                   # so orientation is the identity quaternion

# rows * cols values, row-major (index = r * cols + c).
# Each value = terrain height at the sample minus base height, m (negative where the ground is below the base).
float32[] heights
