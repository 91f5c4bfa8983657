# Brake command from the controller to the rig.

uint8 TYPE_TORQUE=0      # apply the torques below
uint8 TYPE_RELEASE=1     # release the brakes (zero torque)
uint8 TYPE_HOLD=2        # keep the last applied torque

std_msgs/Header header
uint64 state_sequence    # RigState.sequence of the state this command answers (0: none)
bool enable              # false: the rig treats the command as TYPE_RELEASE
uint8 command_type       # TYPE_*
float64[2] torque        # [N m] brake torque magnitude per wheelset (0 front, 1 rear), >= 0
float64[2] slip_reference  # [-] slip reference the controller tracks per wheelset (NaN if none)
uint32 compute_time_ns   # [ns] controller compute time for the callback that produced this
