# Rig state of one output frame.
# header.stamp is the time of the frame (simulated time in simulation), not the publish time.
# Arrays are indexed by wheelset (0 front, 1 rear) or by roller (2 * wheelset + side,
# side 0 left, 1 right).

uint8 FRICTION_DRY=0
uint8 FRICTION_WET=1
uint8 FRICTION_CUSTOM=2

std_msgs/Header header
uint64 sequence                        # frame sequence number, starts at 1, +1 per frame
float64 sim_time                       # [s] time of the frame since the start of the run
float64[4] roller_surface_speed        # [m/s] roller angular speed times roller radius
float64[2] wheelset_slip               # [-] 1 - omega * r0 / v per wheelset
float64[2] wheelset_lateral            # [m] wheelset lateral displacement, positive left
float64[2] wheelset_yaw                # [rad] wheelset yaw angle, positive counter-clockwise from above
uint8[4] friction_condition            # FRICTION_* per wheel, indexed like the rollers
string friction_set                    # name of the friction parameter set in use
bool healthy                           # false once the plant stopped on a fault
