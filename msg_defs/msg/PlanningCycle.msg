# The scheduler's own record of one planning cycle, for the audit trail. Published twice per
# cycle: when it starts (event "started": what it plans against and with which settings) and
# when it ends ("finished" with every candidate and the choice, "failed" or "cancelled").

# Events.
string EVENT_STARTED=started
string EVENT_FINISHED=finished
string EVENT_FAILED=failed
string EVENT_CANCELLED=cancelled

# stamp: when the event happened.
std_msgs/Header header
# Identifies the scheduler process run (its start time and host/pid): cycle ids restart per run.
string scheduler_run_id
# Planning cycle id (the one on its PlanningStatus, Schedule and ValidationReport messages).
uint64 planning_cycle_id
# One of the EVENT_* constants.
string event

# Inputs: the constraint set (revision and SHA-256 of its config) and blackout revision.
uint64 constraint_revision
string config_sha256
string scenario_name
builtin_interfaces/Time horizon_start
builtin_interfaces/Time horizon_end
uint64 blackout_revision
string blackout_reason
uint32 n_blackout_windows

# Planner settings (scheduler_node parameters).
string planner
string heuristic
uint32 variants
int64 seed
uint32 rollouts
uint32 warm_start_steps
# The policy used (drl): its path and the SHA-256 of the file; empty for the heuristics.
string policy_path
string policy_sha256
# The training configuration the policy goes with (config/training.yaml form) and its SHA-256.
string training_config_yaml
string training_config_sha256

# Results (event finished): every candidate, the index of the chosen one (-1: none), and the
# chosen schedule's method, cost and the scheduler's own feasibility check.
CandidateResult[] candidates
int32 chosen_candidate
string method
float64 cost
bool feasible
uint32 n_violations
# Wall time of the cycle so far, seconds.
float64 wall_s
# Readable detail: the error (failed), what superseded it (cancelled), planner notes.
string message
string[] notes
# Fingerprint of the scenario the cycle built (names the scenario model and inputs).
string scenario_fingerprint

# A replan (empty on a plan from scratch): the mission time the scheduler's clock gave, the
# uplink lead (approved blocks starting before mission time + lead are frozen), and what
# changed against the approved plan.
builtin_interfaces/Time mission_time
uint32 uplink_lead_s
string plan_changes          # one line: kept / moved / removed / added by frozen, near a
                             # changed window (+-12 h) and elsewhere, with J before and after
string plan_changes_json     # the same block by block (model.plan_changes.PlanChanges.as_dict)
# The consent of the update that made the blackout revision to change the frozen window
# (BlackoutUpdate.change_frozen): without it a replan only removes there what the new blackouts
# rule out.
bool change_frozen
# Every change inside the frozen window, one line each with its reason (the block, its time,
# the blackout that rules it out); empty: the frozen window is as approved.
string[] frozen_changes
# Every fallback, in words: the DRL planner to the heuristic, the repair to a plan of
# everything after the freeze anew; empty: none.
string fallback
