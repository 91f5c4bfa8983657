# State of one wheel-roller contact point at the end of an output frame.
# Forces act on the wheel, in the contact frame: x along the rolling direction (forward),
# y lateral (positive to the left), z along the contact normal. SI units.

uint8 POINT_TREAD=0
uint8 POINT_FLANGE_ROOT=1
uint8 POINT_FLANGE=2

uint8 wheelset                    # 0 front, 1 rear
uint8 side                        # 0 left, 1 right
uint8 point                       # POINT_* (the real-time model reports POINT_TREAD only)
bool active                       # true while the point carries load

float64 normal_force              # [N]
float64 creep_force_longitudinal  # [N]
float64 creep_force_lateral       # [N]
float64 spin_moment               # [N m]
float64 creepage_longitudinal     # [-]
float64 creepage_lateral          # [-]
float64 spin_creepage             # [1/m]
float64 adhesion_coefficient      # |tangential force| / normal force [-]
float64 friction_coefficient      # friction coefficient in use [-]
float64 lateral_position          # [m] contact point on the wheel profile, from the tape circle
float64 contact_angle             # [rad]
float64 rolling_radius            # [m]
float64 semi_axis_a               # [m] contact patch semi-axis, rolling direction
float64 semi_axis_b               # [m] contact patch semi-axis, lateral
