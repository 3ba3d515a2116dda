# The approver's decision on one candidate schedule, approved or not, once the reports of every
# required validator are in. Closes a planning cycle in the audit trail.

# stamp: when the decision was made.
std_msgs/Header header
# Planning cycle and blackout revision of the candidate decided on.
uint64 planning_cycle_id
uint64 blackout_revision
# True when the candidate was republished as the approved schedule.
bool approved
# Why (e.g. "approved", "rejected by [science_ops]", "honours revision 2, current is 3").
string reason
# The required validators and their verdicts (verdicts[k] is validators[k]'s report ok).
string[] validators
bool[] verdicts
# The candidate's science cost J and number of activity blocks.
float64 cost
uint32 n_blocks
# The signed approval published with the approved schedule (approved only; empty otherwise, and
# its signature empty when the approver has no key).
ScheduleApproval approval
