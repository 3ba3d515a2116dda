# The scenario and constraint configuration every node plans and validates against.
# Published latched by constraint_input_node; a node rebuilds the same scenario from it.

# stamp: when this constraint set was loaded.
std_msgs/Header header
# Revision of the constraint configuration (1 at start; +1 per reload).
uint64 revision
# Name of the horizon, e.g. "one_month".
string scenario_name
# Horizon start t_0 and end t_f, UTC.
builtin_interfaces/Time horizon_start
builtin_interfaces/Time horizon_end
# The complete scenario configuration (config/scenario.yaml form) as YAML text.
string config_yaml
# SHA-256 of config_yaml, to name the configuration in logs and audit records.
string config_sha256
# The mission state at horizon_start (model/mission.py MissionState, as JSON): the executed
# history the horizon is planned after (its last days replayed as frozen blocks, the clocks
# that reach further back, the star data so far). Empty: a fresh spacecraft, nothing before
# the horizon (a fixed horizon, or the first week of the node set's operations).
string mission_state_json
# SHA-256 of mission_state_json (empty with it).
string mission_state_sha256
