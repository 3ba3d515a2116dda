# The verdict of one validator on one schedule.

# stamp: when the validation finished.
std_msgs/Header header
# Name of the validator that produced the report (a parameter, e.g. "mission_ops", "science_ops").
string validator
# Planning cycle and blackout revision of the schedule judged.
uint64 planning_cycle_id
uint64 blackout_revision
# True when no violation was found and every check ran.
bool ok
# Constraint ids of the checks that ran.
string[] checks_run
# The reading of the paper's text judged by: "mission" (the documented mission-planner reading)
# or "paper" (the text wherever the two differ; docs/validator.md).
string readings
# Every violation found (empty when ok).
ConstraintViolation[] violations
# Wall time the validation took, seconds.
float64 elapsed_s
