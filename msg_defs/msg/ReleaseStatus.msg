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
# Readable state, e.g. "waiting for science_ops".
string message
