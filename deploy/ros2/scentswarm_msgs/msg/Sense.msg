# What one scentswarm vehicle measured at one sample (published by its agent
# on /vehicle_{id}/sense). Bearings are in the vehicle's frame, from its
# controlled point P, counter-clockwise from its heading.

# Sample index k (the simulated time is k times the sample period).
uint64 tick

# Measured bearing to the scent source, rad, in [0, 2*pi).
float64 goal_bearing

# Whether a neighbour was within sensing range; the two fields after it are
# 0 when none was.
bool neighbour_seen
# Measured range to the nearest neighbour's controlled point, m.
float64 neighbour_range
# Its measured bearing, rad, in [0, 2*pi).
float64 neighbour_bearing
