# Timing of one output frame, in the spirit of the paper's t_tout breakdown (eq. 1):
# compute time per phase, the frame deadline and whether it was missed.
# Durations are integer nanoseconds of the monotonic (steady) clock.

std_msgs/Header header
uint64 sequence             # frame sequence number, as in RigState
uint32 steps                # integration steps in the frame (4 at 0.25 ms per 1 ms frame)
int64 period_ns             # nominal frame period
int64 frame_start_ns        # steady-clock time the frame started (for rate and jitter)
int64 deadline_ns           # steady-clock deadline of the frame (0 when not paced)
int64 lateness_ns           # publish time minus deadline; > 0 means late
bool overrun                # compute time exceeded the period
int64 contact_ns            # wheel-roller contact forces
int64 couplings_ns          # suspension couplings (springs, dampers, bumpstops, friction)
int64 mass_ns               # mass matrix, constraints, accelerations
int64 integrator_ns         # integrator stage updates
int64 output_ns             # output assembly (the paper's data storage)
int64 total_ns              # compute time of the whole frame
