# One operator's sign-off of an approved schedule, for release to the spacecraft. A schedule is
# released once one operator of each team (mission operations, science operations; teams and
# operators are in the operator key file) has signed its content hash.

# stamp: when the operator signed.
std_msgs/Header header
# Who signs (names the key), and for which team (mission_ops or science_ops).
string operator_id
string team
# The approved schedule signed: "<planning cycle>/<blackout revision>", and the SHA-256 of its
# content (interfaces/content_hash.py: the blocks and images that would be uplinked).
string schedule_id
string content_sha256
# Per-operator sequence number, strictly increasing: a replayed sign-off is refused.
uint64 sequence
# HMAC-SHA256 (hex) over the canonical content of every other field, with the operator's key
# (the scheme of BlackoutUpdate.signature).
string signature
