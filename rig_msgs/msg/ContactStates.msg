# Every wheel-roller contact point of one output frame.
# header.stamp is the simulated (or measured) time of the frame, not the publish time.
std_msgs/Header header
uint64 sequence                   # frame sequence number, as in RigState
ContactState[] contacts
