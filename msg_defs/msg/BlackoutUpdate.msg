# A request to change the blackout set. It names the revision it was made against so that a stale
# update (made against an older revision) is rejected instead of silently applied.

# stamp: when the operator issued it.
std_msgs/Header header
# Identifier of this update, echoed in the result (free text, unique per operator).
string update_id
# BlackoutSet.revision the operator was looking at when making this update.
uint64 base_revision
# Windows to add (ids must be new).
Blackout[] add
# Ids of windows to remove (must exist).
string[] remove
# Ids of windows to shift in time (must exist); shift_by_s[k] applies to shift_ids[k].
string[] shift_ids
# Signed shift in seconds for each of shift_ids (a multiple of 30).
int64[] shift_by_s
# Who made the update (operator id; names the key that signs it).
string operator_id
# Why (free text, recorded in the audit trail).
string reason
# The operator's consent to move or add blocks inside the frozen (already uplinked) near-term
# window. Without it a replan only removes, there, the blocks the new blackouts rule out; with
# it the repair may change the frozen day, which then needs a new uplink.
bool change_frozen
# Per-operator sequence number, strictly increasing: a replayed update is rejected.
uint64 sequence
# HMAC-SHA256 (hex) over the canonical content of every other field, with the operator's key.
# Empty only where the constraint node runs with authentication off (demo configuration).
string signature
