# The release authority's judgement of one sign-off, accepted or refused, for the audit trail.

# stamp: when the sign-off was judged.
std_msgs/Header header
# The sign-off's fields as received.
string operator_id
string team
string schedule_id
string content_sha256
uint64 sequence
string signature
# Accepted (counts toward the release), or refused with its reason; or void: accepted once, then
# made void by a newer approved schedule.
string VERDICT_ACCEPTED=accepted
string VERDICT_REFUSED=refused
string VERDICT_VOID=void
string verdict
bool accepted
string reason
