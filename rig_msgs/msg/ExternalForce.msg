# Simulation input: an external force on one body, for the given duration.
std_msgs/Header header
string body               # e.g. "car_body", "bolster", "side_frame_left", "wheelset_front"
float64[3] force          # [N] in body axes: x longitudinal, y lateral (left), z vertical (up)
float64 duration          # [s] how long the force acts from reception; <= 0 removes the force
