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
# The DRL scheduler: environment (observation, reward shaping) and MaskablePPO
# training profiles. Read by carruthers_ros/drl/env_config.py (section env: EnvConfig, whose
# fields are these keys, with no defaults of their own),
# carruthers_ros/drl/training.py (profiles) and carruthers_ros/drl/rollout.py (rollout).
# "paper:" marks a value the paper's DRL section states; everything else is ours.

env:
  # Time advance. Neither changes what a schedule can be, only how many decisions it takes.
  skip_idle: true              # fast-forward over cells where no block is statically possible
                               # (ScheduleBuilder.skip_to_opportunity): blackouts, guard windows
  auto_wait_forced: true       # a cell where the mask leaves only do-nothing is passed without
                               # asking the agent (a forced do-nothing, never penalised)
  masking: true                # false: action_masks() allows everything and a masked block is
                               # executed anyway (the plain-PPO ablation)
  invalid_action: wait         # a masked block chosen while masking is on: wait | raise
  cost_seeds: []               # ours: ScienceCost noise seeds, one drawn per episode for J'
                               # ([]: the single cost_seed). J' on one draw fits that draw: the
                               # seed-0 policy scored J 11.600 on seed 0, 11.953 on seeds 1-4
  star_visits: 0               # ours: the most blocks of any one star in an episode,
                               # masked once reached; 0: no cap (the paper's mask)
  new_stars_first: false       # ours: a repeat is masked while a star not yet
                               # observed is allowed
  ration_regime3: false        # ours: POWER-4's 12 h of Regime 3 a 4-week block
                               # only for the stars that have no start outside it, at their
                               # cheapest starts (within ration_regime3_slack_min of Regime 3)
  ration_regime3_slack_min: 30
  hold_to_next_event: true     # the mask charges a star's held pointing to the next event,
                               # as the paper's reading of s_c(i) does (no 600 s cap), and
                               # do-nothing is masked while it would idle on a star outside
                               # Regime 1 past that charge: schedules hold in both readings.
                               # false: the mission reading's 600 s only (env v0)
  star_budget: null            # ours: time on stars as a mask, as the heuristics'
                               # star_budget counts it ({fraction, pacing, slack}; null: none)
  slots: null                  # ours: the slot env's settings ({k, gain_decades, draws}, see
                               # config/training_general.yaml); null: ScheduleEnv itself
  guard:                       # ours, beyond the paper's mask: the required sequences by
                               # construction (the paper leaves them to rewards; measured without
                               # the guard: 6/50 one-month rollouts missed SCI-3/5, 50/50 two-month
                               # ones missed SCI-4). Masking off (the ablation) turns it off too.
    sci3: true                 # while a day's SCI-3 is pending no block may end after its last
                               # possible start that day; from sci3_slack_min before it, it is the
                               # only choice
    sci3_slack_min: 0
    sci5: true                 # calibration masked before 21 h of Earth imaging; the only choice
                               # once due and possible
    sci4_urgent_remaining: 1.0 # a pending SCI-4 target is the only choice when possible and at most
                               # this share of its statically possible starts is left (1: at the
                               # first chance; 0: off)
  observation:
    extras: true               # beyond the paper's list: time of day, SCI-3-done-today flag,
                               # POWER-2 chain age, SCI-5-due flag (>= 21 h of Earth imaging):
                               # the two deadlines are hard to infer from the paper's entries
    star_count_scale: 0        # per-filter star counts are divided by this (0: number of stars)
    chances: false             # ours: per star block, the statically possible starts
                               # left whose span is Regime 1 throughout / at most Regime 2 / any
    chance_grid_s: 600         # the clock grid those counts are kept on (memory: rows x stars x 3)
    gains: false               # ours: per star block, the drop in the OED state's
                               # A-criterion it would bring now, over A (what greedy A-optimal
                               # ranks by), log-scaled
    gain_decades: 6            # 10^-gain_decades of A maps to 0, all of A to 1
  reward:
    do_nothing: -0.005         # paper: "a small baseline penalty whenever do-nothing is selected"
    invalid_action: -0.1       # a masked block chosen (only reachable with invalid_action: wait)
    star_second: 0.0           # ours: cost per second of star time (a star block's
                               # first image to its last image end); 0: off
    oed_potential:             # ours: shaping gamma Phi(s') - Phi(s), Phi = -scale x
      scale: 0.0               # criterion of the noise-free OED state (prior + Fisher of the
      gamma: 0.99              # stars so far); 0: off. gamma = ppo.gamma keeps the optimal policy;
      criterion: log_a         # 1 makes the criterion's drop an objective. log_a | a (A-criterion)
      a_cap: 0.0               # A is capped at this (0: not): the prior's A (1,930, one month)
                               # drops to ~0.4 at the first star, then to ~0.12 over 300 blocks
    sci3_done: 1.0             # paper: positive reward for the mandatory sequences (first SCI-3 of a day)
    sci4_done: 20.0            # paper: ... and each SCI-4 calibration target. A one-off
                               # action needs a strong signal or its logit withers: with 1 or 5
                               # cal:andromeda (regime 2/3 only, gone after day 15) was never
                               # learnt in 300k steps; with 20 all 18 are by ~150k
    sci5_done: 2.0             # a correctly timed SCI-5 (ours: the paper rewards SCI-3/4 only;
                               # without it the 21-24 h window is learnt far more slowly). With
                               # the guard on it buys extra calibrations (8 vs 3), yet 0 measured
                               # worse J (11.756 vs 11.600: fewer distinct stars; docs/drl.md)
    sci3_missing: -50.0        # paper: heavy penalty per day left without SCI-3 (heavy: well
                               # above a whole episode's J' rewards, O(50))
    sci3_missing_at: day_end   # episode_end (the paper's wording) | day_end: the same penalty
                               # charged when the day is over (credit assignment)
    sci4_missing: -50.0        # paper: heavy penalty per SCI-4 target never executed
    sci4_missing_at: last_chance  # episode_end | last_chance: when the clock passes the
                               # target's last statically possible start
    sci5_violation: -50.0      # paper: heavy penalty per SCI-5 gap broken, when it breaks
    partial:                   # paper: partial validation J' every two simulated days
      every_days: 2            # paper
      alpha_min: 1.0           # paper: alpha = 29 (1 - cos(pi theta^2)) / 2 + 1, 1 -> 30
      alpha_max: 30.0
      scale: 10.0              # multiplies every J' reward (J' of one month is O(1) here)
      first_scale: 1.0         # the first evaluation's reward is -first_scale * scale * J'
      ground_truth: per_episode  # per_episode: one random g per episode, so successive J' compare
                               # like with like; per_evaluation: a fresh g each time, the
                               # improvement computed on that g for both schedules (2 J' calls)
      before_first_star: unobserved  # unobserved: J' of nothing observed is the cost's
                               # unobserved penalty (J({}) / |G|), so a star-free policy is not
                               # spared the first penalty; skip: no evaluation until a star
      final: true              # one more evaluation when the horizon ends

# MaskablePPO profiles. `ppo` is passed to the MaskablePPO constructor as is.
profiles:
  paper:
    n_envs: 24                 # paper: 24 vectorised environments
    n_workers: auto            # processes hosting them (auto: one per core, at most n_envs)
    total_timesteps: 10000000  # paper: 10^7
    checkpoint_every: 500000   # environment steps
    torch_threads: 1           # sb3-contrib tracker: small MLPs are fastest single-threaded
    normalize_reward: false
    ppo:
      n_steps: 256             # paper: 24 x 256 = 6,144 decision steps per update
      batch_size: 64           # SB3 default (not stated in the paper)
      n_epochs: 10             # SB3 default
      learning_rate: 3.0e-4    # SB3 default
      gamma: 0.99              # SB3 default
      gae_lambda: 0.95         # SB3 default
      clip_range: 0.2          # SB3 default
      ent_coef: 0.0            # SB3 default
      vf_coef: 0.5             # SB3 default
      policy_kwargs:
        net_arch:
          pi: [128, 128]       # paper: two hidden layers 128-128
          vf: [256, 256, 128]  # paper: three hidden layers 256-256-128
  small:                       # sized for a 2-core machine: ~30 min of training
    n_envs: 16                 # 16 x 128 = 2,048 steps per update, as 8 x 256, but one policy
    n_workers: 2               # forward per 16 env steps instead of per 8 (measured 856 -> 867
    total_timesteps: 1500000   # steps/s); the update (80 minibatch steps) is the rest
    checkpoint_every: 100000
    torch_threads: 1
    normalize_reward: true     # returns span -400..+50: a normalised value target learns faster
    ppo:
      n_steps: 128
      batch_size: 256
      n_epochs: 10             # SB3 default. Fewer, larger minibatches (profile fast) run faster
                               # but learn worse per hour: the update is what learns
      learning_rate: 3.0e-4
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.005          # a little exploration for the one-off SCI-4 actions
      vf_coef: 0.5
      policy_kwargs:
        net_arch:
          pi: [128, 128]       # the paper's networks
          vf: [256, 256, 128]
  fast:                        # the issue's >= 1,000 steps/s: measured 1,456 steps/s (2 M steps in
    n_envs: 16                 # 23 min) but 20 minibatch steps per update instead of 80: its best
    n_workers: 2               # one-month rollout was J 11.897 (29 stars), worse than the
    total_timesteps: 2000000   # heuristics; kept for the throughput figure and comparison
    checkpoint_every: 100000
    torch_threads: 1
    normalize_reward: true
    ppo:
      n_steps: 128
      batch_size: 512
      n_epochs: 5
      learning_rate: 3.0e-4
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.005
      vf_coef: 0.5
      policy_kwargs:
        net_arch:
          pi: [128, 128]
          vf: [256, 256, 128]
  smoke:                       # tests: a few hundred steps
    n_envs: 2
    n_workers: 0               # 0: all envs in this process (DummyVecEnv)
    total_timesteps: 256
    checkpoint_every: 0
    torch_threads: 1
    normalize_reward: false
    ppo:
      n_steps: 64
      batch_size: 64
      n_epochs: 2
      policy_kwargs:
        net_arch:
          pi: [32, 32]
          vf: [32, 32]

rollout:
  episodes: 50                 # paper: 50 full episodes of the stochastic policy
  workers: auto                # processes (auto: one per core)
  seed: 1000                   # episode k uses seed + k
