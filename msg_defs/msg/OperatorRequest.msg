# The audit trail's record of one operator request, as received, and its verdict: a blackout
# update on the topic, a replan goal, an apply-update service call, a sign-off, a constraint
# update. Who asked, for
# what (every field of the request), with which signature, and what was decided.

# Kinds of request.
string KIND_BLACKOUT_UPDATE=blackout_update
string KIND_REPLAN_GOAL=replan_goal
string KIND_APPLY_UPDATE=apply_update
string KIND_SIGNOFF=signoff
# A constraint update (ConstraintUpdate), on its topic or through its apply service.
string KIND_CONSTRAINT_UPDATE=constraint_update
string KIND_APPLY_CONSTRAINT_UPDATE=apply_constraint_update
# A cancel request of a replan goal: it carries no signature; request_id and operator_id are
# those of the goal's update.
string KIND_REPLAN_CANCEL=replan_cancel

# stamp: when the request was judged.
std_msgs/Header header
# One of the KIND_* constants.
string kind
# The request's own id (BlackoutUpdate.update_id; "<schedule id>" for a sign-off): a request
# sent again with the same id and content is answered with its first verdict and changes nothing.
string request_id
# Who asked (the operator id that names the signing key) and the signature as received.
string operator_id
string signature
# Every field of the request, as sorted JSON (what the signature covers, plus the signature).
string fields_json
# The verdict: accepted, or refused with the reason; a repeat of an earlier request says so.
bool accepted
bool duplicate
string reason
# The blackout revision in force after judging it (0 where the request does not touch it).
uint64 revision
