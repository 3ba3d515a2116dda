# A candidate or approved operations schedule for the planning horizon.

# Feasibility verdicts.
uint8 FEASIBILITY_UNKNOWN=0
uint8 FEASIBILITY_FEASIBLE=1
uint8 FEASIBILITY_INFEASIBLE=2

# stamp: when the schedule was produced; frame_id: unused (empty).
std_msgs/Header header
# Identifier of the planning cycle that produced it (monotonic per scheduler run).
uint64 planning_cycle_id
# Revision of the blackout set this schedule honours (BlackoutSet.revision).
uint64 blackout_revision
# Horizon start t_0, UTC.
builtin_interfaces/Time horizon_start
# Horizon end t_f, UTC.
builtin_interfaces/Time horizon_end
# The activity blocks, in time order.
ActivityBlock[] blocks
# Science cost J(I) of the paper's equation (2); lower is better. NaN when not evaluated.
float64 cost
# One of the FEASIBILITY_* constants, as judged by the producer's own check.
uint8 feasibility
# Planner that produced it, e.g. "drl", "heuristic-baseline", "heuristic-a-optimal", "heuristic-d-optimal".
string method
# The approver's signed approval (interfaces/auth.py): set on the approved schedule only, empty
# on a candidate. The content hash leaves it out: it covers what would be uplinked.
ScheduleApproval approval
