# Operator command: the friction condition applied to the rig (water on, dry running).
# The simulator switches the contact parameter set; the brake controller picks its slip
# reference from it. A real rig publishes it from the operator panel.

uint8 DRY=0
uint8 WET=1
uint8 CUSTOM=2

std_msgs/Header header
int8 wheel                # roller/wheel index 0..3, or -1 for all wheels
uint8 condition           # DRY, WET or CUSTOM
string parameter_set      # friction parameter set for CUSTOM (ignored otherwise)
float64 slip_reference    # [-] slip reference override for the controller; NaN: by condition
