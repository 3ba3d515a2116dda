# Progress of a planning cycle, published as it runs.

# Phases of a planning cycle.
string PHASE_IDLE=idle
string PHASE_TRAINING=training
string PHASE_ROLLOUT=rollout
string PHASE_VALIDATING=validating
string PHASE_DONE=done
string PHASE_CANCELLED=cancelled
string PHASE_FAILED=failed

# stamp: when this status was published.
std_msgs/Header header
# Planning cycle this status is about.
uint64 planning_cycle_id
# Blackout revision the cycle plans against.
uint64 blackout_revision
# One of the PHASE_* constants.
string phase
# Progress of the whole cycle, 0..1.
float32 progress
# Readable detail, e.g. an error message when phase is failed.
string message
# The lowest science cost J among the feasible candidates this cycle has found so far (NaN until
# one is known, and in statuses that are not about a running cycle).
float64 best_cost
