# A schedule released for uplink: approved by the validators and signed by one operator of each
# required team. Latched; also written as the uplink product (JSON and this message, serialized).

# stamp: when it was released.
std_msgs/Header header
# "<planning cycle>/<blackout revision>", and the SHA-256 of the schedule's content, which each
# sign-off signed.
string schedule_id
string content_sha256
Schedule schedule
# The accepted sign-offs that released it, one per required team.
SignOff[] signoffs
