# The approving validator's signed approval of one schedule. The release authority lets operators
# sign a schedule only once it has verified this approval (signature by a known approver, not
# replayed or older than the approval it holds) and the revisions it names are the ones in force.
# Carried inside the approved Schedule, which is latched: a late-joining release node gets the
# plan and its approval in one message. Empty on a candidate schedule.

# stamp: when the schedule was approved (wall clock, UTC; frame_id unused).
std_msgs/Header header
# The approving validator: the id of its key in the operator key file, a member of the approvers
# team (keygen --team approvers).
string approver_id
# The schedule approved: "<planning cycle>/<blackout revision>", and the SHA-256 of its content
# (interfaces/content_hash.py: the blocks and images that would be uplinked).
string schedule_id
string content_sha256
# What it was validated against: the blackout revision (BlackoutSet.revision) and the
# constraint set (ConstraintSet.revision and config_sha256).
uint64 blackout_revision
uint64 constraint_revision
string constraint_sha256
# The validators whose clean reports approved it.
string[] validators
# Per-approver sequence number, strictly increasing: a replayed or older approval is refused.
uint64 sequence
# HMAC-SHA256 (hex) over the canonical content of every other field, with the approver's key
# (the scheme of BlackoutUpdate.signature and SignOff.signature, interfaces/auth.py). Empty: an
# unsigned approval (the approver has no key), which the release node refuses.
string signature
