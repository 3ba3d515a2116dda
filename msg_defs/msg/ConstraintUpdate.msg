# A signed change of the mission's constraints (the paper's constraint volatility: power
# budgets, exposure limits, the SCI-4 targets), sent by an operator to the constraint input
# node (topic or the ApplyConstraintUpdate service). Accepted, it gives the next ConstraintSet
# revision, which the scheduler replans; refused, the constraint set in force stays.

# stamp: when the operator signed it (a stale update is refused).
std_msgs/Header header
# The operator's id of this request: sent again, it gets its first verdict and changes nothing.
string update_id
# The ConstraintSet revision it changes (a change of an older revision is refused).
uint64 base_revision
# Limits to set, by name (model/rules.py Limits, in seconds: power_negative_max for POWER-2,
# regime2_per_day, regime3_per_period, recovery_min, blackout_guard, max_image, dark_every),
# each with its new value in limit_values_s; a value outside its physical range is refused.
string[] limit_names
int64[] limit_values_s
# SCI-4 calibration targets to add to or remove from the set to meet (config/
# calibration_targets.yaml names).
string[] add_calibration_targets
string[] remove_calibration_targets
string operator_id
string reason
# Consent to move or add blocks inside the frozen (uplinked) day to meet the change.
bool change_frozen
# Per operator, strictly increasing (shared with its blackout updates): replay protection.
uint64 sequence
# HMAC-SHA256 over every other field (interfaces/auth.py), hex.
string signature
