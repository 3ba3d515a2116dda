# The constraint input node's verdict on one ConstraintUpdate.

std_msgs/Header header
string update_id
bool accepted
# Why it was refused, or what it changed.
string reason
# The ConstraintSet revision in force after it.
uint64 revision
