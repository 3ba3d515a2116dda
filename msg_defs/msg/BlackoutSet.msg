# The current set of blackout windows, as one revision.

# stamp: when this revision was made.
std_msgs/Header header
# Revision number: starts at 1 for the scenario's configured windows, +1 per accepted update.
uint64 revision
# All windows of this revision, in time order, non-overlapping.
Blackout[] windows
# Why this revision exists (the accepted update's reason, or "scenario configuration").
string reason
# The consent of the update that made this revision to change the frozen (already uplinked)
# window (BlackoutUpdate.change_frozen); false for the configured windows.
bool change_frozen
