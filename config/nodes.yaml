# Copyright 2026 The carruthers_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
#
# Parameters of the node set, keyed by node name (used by bringup and launch/).
constraint_input_node:
  ros__parameters:
    scenario_config: ''          # empty: the embedded default (config/scenario.yaml)
    horizon: clock               # clock: the horizon that contains now on the ROS clock (wall
                                 # time; /clock with use_sim_time): from 00:00 UTC of today,
                                 # horizon_days long. A named horizon of the scenario config
                                 # instead (one_month: the paper's 2025-11-10 month; empty: the
                                 # config's default), or start_utc and end_utc
    horizon_days: 30
    # The weekly cycle: every planning_period_days the horizon rolls on, planned after the
    # executed history (what the released plan put before the new period); the roll comes
    # planning_lead_s before the period starts (more than the scheduler's uplink_lead_s:
    # time to plan, sign off and uplink). 0: one horizon, never rolled.
    planning_period_days: 7
    planning_lead_s: 172800
    frozen_lead_s: 86400         # the scheduler's uplink_lead_s: a storm campaign that ends
                                 # before now + this is refused (the frozen near term)
    start_utc: ''
    end_utc: ''
    # Mission configuration: blackout updates must be HMAC-signed by a known operator.
    authentication: true
    operator_keys: '~/.config/carruthers_ros/operator_keys.yaml'   # mode 0600, outside the repo
    max_update_age_s: 600.0
    replay_state: ''             # e.g. ~/.local/state/carruthers_ros/replay.json
    state_file: ''               # e.g. ~/.local/state/carruthers_ros/blackouts.json: survive restarts

scheduler_node:
  ros__parameters:
    autostart: true              # a lifecycle node: configure and activate at start (the launch
                                 # file sets false and drives the transitions itself)
    planner: drl                 # drl: MaskablePPO policy + Monte Carlo rollout; heuristic
    heuristic: d_optimal         # the heuristic: a planner option, and drl's fallback
    variants: 2
    seed: 0
    policy_path: ''              # empty: the previous cycle's policy, else the one shipped for
                                 # the horizon (policies/, trained by `drl train`)
    rollouts: 50
    repair_rollouts: 50          # a repair's episodes (the readiness demo's maneuver repair:
                                 # 1 of 50 feasible with the one-month specialist, SCI-5)
    general_policy: true         # no specialist fits the horizon (a rolled week, another month,
                                 # a changed constraint): the general policy, zero-shot
    warm_start_steps: 30000      # when the blackouts differ from those the policy was trained on
                                 # (a blackout update): train this many steps from it first
    policy_dir: out/drl          # warm-started policies, one folder per cycle
    fallback_heuristic: true     # no policy fits the scenario: plan with the heuristic, and say so
    repair: true                 # a replan keeps every approved block still feasible and fills
                                 # only the freed time (docs/replanning.md)
    uplink_lead_s: 86400         # blocks starting before now + 24 h are frozen (uplinked). "now"
                                 # is the ROS clock: wall time here; /clock with use_sim_time in
                                 # the demo and the tests. A first plan puts nothing before it
                                 # either: it starts at the first 00:00 UTC after now + 24 h
    reoptimise_gain: 0.0         # > 0: plan everything after the freeze anew too, and take it when
                                 # its J is lower by more than this share (0: keep the plan)
    ray_address: ''              # e.g. 10.0.0.5:6379: the rollout's episodes on that Ray cluster;
                                 # unreachable: rolled out here, said on the status topic
    rollout_gain_prior: 30.0     # the rollout weights the policy's star choice by each star
                                 # block's drop in the A-criterion to this power: the best
                                 # held-out J on both horizons (docs/drl/rollout.md); 0: the
                                 # paper's rollout
    # With repair off: plan from scratch and choose among the candidates.
    stability_tolerance: 0.005   # a replan keeps most of the approved plan among candidates within
                                 # 0.5 % of the best J (J of one schedule spreads by 1.8 % between
                                 # noise seeds of the cost: measured, 8 seeds, one month)
    stability_window_s: 3600     # a block still starting within an hour of its approved start is
                                 # kept (same target and images). Measured on the shifted-maneuver
                                 # warm start: 17 of 320 blocks kept exactly, 53 within an hour
    settle_s: 1.0                # a burst of updates costs one planning cycle
    decision_timeout_s: 600.0    # replan action: abort a goal whose candidate gets no decision

# The paper's two validation teams: mission operations judges spacecraft safety, science
# operations the science constraints; approval needs both clean.
mission_ops_validator:
  ros__parameters:
    validator_name: mission_ops
    checks: [INST-1, INST-2, INST-3, INST-4, INST-5, INST-6, INST-7, INST-8,
             POWER-1, POWER-2, POWER-3, POWER-4, POWER-5, POWER-6]
    readings: mission            # or paper: the paper's text wherever docs/validator.md reads it
                                 # otherwise (sticky pointing uncapped, POWER-5 on whole events)
    approver: true
    required_validators: [mission_ops, science_ops]
    restore_from: ''             # e.g. out/audit: a restarted approver republishes the last plan
    # Its approvals are signed with this key (keygen --operator mission_ops_validator --team
    # approvers): the release node releases only what it signed. No key: unsigned, never released.
    approver_keys: '~/.config/carruthers_ros/operator_keys.yaml'
    approver_id: mission_ops_validator

science_ops_validator:
  ros__parameters:
    validator_name: science_ops
    checks: [SCI-1, SCI-2, SCI-3, SCI-4, SCI-5]
    readings: mission
    approver: false
    required_validators: ['']

# The audit trail: every planning cycle to its own MCAP file (docs/audit.md).
audit_recorder_node:
  ros__parameters:
    directory: out/audit         # one bag directory per run under it; relative to the cwd
    linger_s: 2.0                # a cycle's file closes this long after the approval decision
    flush_s: 1.0                 # chunks reach the disk this often: the most a crash loses

release_node:
  ros__parameters:
    # The operators' keys and their teams (keygen --team), the approver's among them; the same
    # file as the constraint node's.
    operator_keys: '~/.config/carruthers_ros/operator_keys.yaml'
    required_teams: [mission_ops, science_ops]   # one sign-off of each releases a schedule
    max_signoff_age_s: 600.0
    replay_state: ''             # e.g. ~/.local/state/carruthers_ros/signoffs.json
    approver_team: approvers     # the key file's team whose signed approvals are trusted
    approval_state: ''           # e.g. ~/.local/state/carruthers_ros/approvals.json
    uplink_dir: out/uplink       # the uplink products: <cycle>_<revision>_<hash>.json and .cdr
