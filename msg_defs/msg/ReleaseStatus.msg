# Where the newest approved schedule stands on its way to uplink (latched): what an operator sees
# before signing.

# stamp: when this status was published.
std_msgs/Header header
# The approved schedule: "<planning cycle>/<blackout revision>" (empty: none approved yet), its
# content hash, science cost J, number of activity blocks and method.
string schedule_id
string content_sha256
float64 cost
uint32 n_blocks
string method
# What this plan changed against the one before it (the planning cycle's change report;
# empty for a first plan, or when the release authority did not see the cycle's record).
string plan_changes
# The teams whose sign-off a release needs, and the accepted sign-offs so far (operator_ids[k]
# signed for teams[k]).
string[] required_teams
string[] signed_teams
string[] signed_operators
# True once every required team has signed: the schedule is on the released topic.
bool released
# The verified approval of the schedule above: who approved it (the approving validator's key
# id), its sequence number and when.
string approver_id
uint64 approval_sequence
builtin_interfaces/Time approved_at
# The revisions the schedule was approved for: blackout revision, constraint set revision and
# its config_sha256.
uint64 blackout_revision
uint64 constraint_revision
string constraint_sha256
# The revisions in force: the newest blackout set and constraint set the release authority has
# received (0 and empty: none received yet).
uint64 blackout_revision_in_force
uint64 constraint_revision_in_force
string constraint_sha256_in_force
# True when a newer revision is in force than the schedule was approved for and no plan for it is
# approved yet: sign-offs are refused, and message says why.
bool stale
# The newest approval refused (unsigned, forged, unknown approver, replayed or older, not for the
# revisions in force) and why; empty when none was refused since the schedule above was approved.
string refused_schedule_id
string refused_reason
# Readable state, e.g. "waiting for science_ops".
string message
