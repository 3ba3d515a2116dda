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
# The default scenarios every command runs on when given none (loaded by
# carruthers_ros/model/scenario.py). Horizons are the paper's (Tables 1 and 2).
# Blackout cadence and the static sequences are MODELLED: the real Carruthers
# operations plan is not public. Each number says where it comes from.

default: one_month

# The mission's calendar (model/mission.py). Carruthers launched with IMAP on 2025-09-24;
# a horizon may start from launch and end within the first two years. The epoch is the
# first day of the paper's month: POWER-4's 4-week blocks and the blackout cadences count
# from it, so every horizon of the mission shares one calendar.
mission:
  launch_utc: '2025-09-24T00:00:00Z'
  epoch_utc: '2025-11-10T00:00:00Z'
  end_utc: '2027-09-24T00:00:00Z'
  month_days: 30                 # a rolling chain's horizon (the paper's month)
  history_days: 2                # executed history replayed before each horizon
  # A rolling chain plans each month a day past its end and executes only the month: the
  # rules that look a day ahead (POWER-5's 24 h window) then hold across the boundary.
  lookahead_days: 1

horizons:
  one_month:                     # paper Table 1
    start_utc: '2025-11-10T00:00:00Z'
    end_utc: '2025-12-10T00:00:00Z'
  two_month:                     # paper Table 2 and the search-space analysis
    start_utc: '2025-11-10T00:00:00Z'
    end_utc: '2026-01-10T00:00:00Z'

step_s: 30                       # the paper's 30 s grid (DRL section)

# The SCI-4 set to meet: empty means every target of config/calibration_targets.yaml.
# Over the mission: a horizon is due only the targets of the set visible in it (and not
# done earlier); the scenario names the others (Scenario.sci4_not_visible).
calibration_targets: []

# A star is a candidate only if its block fits at least once inside a single
# non-forbidden stretch of its regime timeline over the horizon.
stars:
  max_candidates: 0              # 0: every visible star (the paper: 321 in two months)

blackouts:
  allow_overlap: false           # an overlap is almost always a typing error in an update
  # A repeating window n is at mission.epoch_utc + first_h + n * every_h (any integer n), so
  # every horizon shares one calendar; a horizon gets the windows wholly inside it.
  cadence:
    # Ground contacts: L1 missions downlink through DSN 34 m antennas a few times a
    # week (DSCOVR/ACE-class); 4 h passes every 56 h (~3 per week).
    - {reason: communications, prefix: comm, duration_h: 4, every_h: 56, first_h: 30}
    # Reaction-wheel momentum unloading: weekly at L1 (SOHO/ACE practice), 1 h.
    - {reason: momentum_dump, prefix: dump, duration_h: 1, every_h: 168, first_h: 100}
    # Station keeping at L1: a small burn every ~4 weeks, 6 h window with slews.
    - {reason: maneuver, prefix: sk, duration_h: 6, every_h: 672, first_h: 400}
    # The halo-orbit insertion maneuver NASA reported on 2026-01-08 (two-month horizon).
    - {reason: maneuver, id: maneuver-hoi, start_utc: '2026-01-08T06:00:00Z', duration_h: 12}

# Statically defined image sequences. Steps are [filter, seconds] per channel;
# a filter change inserts INST-5's 30 s gap. Every sequence starts with a >= 5 min
# dark (SCI-1) and keeps < 3 h of open-filter imaging between darks.
sequences:
  # SCI-3: the daily Earth sequence, ~2 h: the exosphere's Ly-alpha in depth, then the
  # crystal windows that separate O I 130.4 and the continuum from Ly-alpha.
  earth:
    target: earth
    steps:
      NFI: [[BLOCKED, 300], [LYA, 3600], [LYA, 1800], [CAF2, 900], [SRF2, 600]]
      WFI: [[BLOCKED, 300], [LYA, 3600], [LYA, 1800], [MGF2, 900], [CAF2, 600]]
  # SCI-5: the responsivity-tracking sequence on the Earth disk, required after
  # 21-24 h of cumulative Earth imaging: every open filter once, with darks.
  calibration:
    target: earth
    steps:
      NFI: [[BLOCKED, 600], [LYA, 300], [CAF2, 300], [SRF2, 300], [BAF2, 300], [SAPPHIRE, 300], [BLOCKED, 300]]
      WFI: [[BLOCKED, 600], [LYA, 300], [MGF2, 300], [CAF2, 300], [BAF2, 300], [SIO2, 300], [BLOCKED, 300]]
  # SCI-4: one sequence per non-stellar calibration target (config/calibration_targets.yaml),
  # each exactly once: a dark, then every open filter for 10 min.
  calibration_target:
    steps:
      NFI: [[BLOCKED, 300], [LYA, 600], [CAF2, 600], [SRF2, 600], [BAF2, 600], [SAPPHIRE, 600]]
      WFI: [[BLOCKED, 300], [LYA, 600], [MGF2, 600], [CAF2, 600], [BAF2, 600], [SIO2, 600]]
