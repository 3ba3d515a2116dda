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
# The 18 SCI-4 non-stellar, non-Earth calibration targets (paper: "321 stellar
# targets + 18 calibration targets"). The paper does not list them; these are
# modelled stand-ins, each with why a Lyman-alpha imager would look there.
# Schedule name: 'cal:<name>'. Each entry is a solar-system body (astropy
# builtin ephemeris) or a fixed direction (frame icrs: ra/dec; ecliptic:
# J2000 mean ecliptic lon/lat; galactic: l/b).
#
# Selection rule: every target must be imageable (panel angle <= the forbidden
# limit in config/geometry.yaml) for a good part of the one-month horizon
# 2025-11-10..2025-12-10, so SCI-4 can be met; test/test_sky.py checks it.
# SCI-4 is a mission requirement (each sequence exactly once in the mission): a
# horizon's due set is the targets visible in it and not yet done (the rest wait
# for their season: in March or June only the Moon is), and a target no horizon
# from launch to mission end can see is a configuration error
# (test/test_mission_dates.py). Seen from L1 the fixed targets below are in
# reach from about October to January, Jupiter from late November to February
# and Andromeda from mid-September to late November of each year.
# With the Sun behind the spacecraft only the anti-Sun half-cone (~47 deg)
# is reachable, so in Nov-Dec the sky near Taurus/Orion/Auriga is. Dropped
# for that reason: Venus, Mars, Mercury (near conjunction), Saturn and
# Neptune (>= 48 deg), the IPH upwind direction (~150 deg), the ecliptic
# poles (90 deg, always) and the galactic poles (>= 54 deg); the entries
# marked "stand-in" replace them.

targets:
  # --- Solar-system bodies -------------------------------------------------
  - name: moon
    body: moon
    rationale: >-
      Extended source of known far-UV albedo (reflected solar Lyman-alpha);
      from L1 it stays within ~15 deg of Earth, so always near the anti-Sun
      point. Flat-field and absolute-response cross-check.
  - name: jupiter
    body: jupiter
    rationale: >-
      Bright Lyman-alpha planetary disk and aurora, a standard FUV point-like
      calibrator; at opposition 2026-01-10, so reachable from mid-November.
  - name: uranus
    body: uranus
    rationale: >-
      Faint unresolved Lyman-alpha source with a long IUE/HST record; at
      opposition 2025-11-21, so near the anti-Sun point all month.

  # --- Interplanetary hydrogen (IPH) and ecliptic-latitude fields ----------
  - name: iph_downwind
    frame: ecliptic
    lon_deg: 72.5   # interstellar H inflow from lon 252.5, lat 8.9 (Lallement et al. 2005)
    lat_deg: -8.9
    rationale: >-
      Downwind direction of the interstellar hydrogen flow: the IPH
      Lyman-alpha minimum, the background floor under the geocorona. Anti-Sun
      in early December.
  - name: ecliptic_north_30
    frame: ecliptic
    lon_deg: 75.0
    lat_deg: 30.0
    rationale: >-
      Stand-in for the north ecliptic pole (always 90 deg from anti-Sun, so
      forbidden): highest reachable ecliptic latitude on the anti-Sun
      meridian, for the IPH latitude dependence.
  - name: ecliptic_south_30
    frame: ecliptic
    lon_deg: 75.0
    lat_deg: -30.0
    rationale: >-
      Stand-in for the south ecliptic pole, mirror of ecliptic_north_30.

  # --- Galactic fields ------------------------------------------------------
  - name: galactic_anticentre
    frame: galactic
    l_deg: 180.0
    b_deg: 0.0
    rationale: >-
      Galactic-plane diffuse FUV background reference; the anticentre is
      anti-Sun in December.
  - name: high_latitude_dark
    frame: galactic
    l_deg: 210.0
    b_deg: -45.0
    rationale: >-
      Stand-in for the galactic poles (>= 54 deg from anti-Sun): a reachable
      high-latitude, low-dust, low-star-density field in Eridanus for the
      diffuse-background and dark-sky level.

  # --- Extended emission sources -------------------------------------------
  - name: crab_nebula
    ra_deg: 83.6331
    dec_deg: 22.0145
    rationale: >-
      M1: compact supernova remnant with a well-measured UV continuum; a
      stable extended source for relative response across the field.
  - name: orion_nebula
    ra_deg: 83.8221
    dec_deg: -5.3911
    rationale: >-
      M42: bright H II region with strong FUV scattered light; tests
      scattered-light and dynamic-range handling near bright stars.
  - name: california_nebula
    ra_deg: 60.20
    dec_deg: 36.42
    rationale: >-
      NGC 1499: large, faint emission nebula filling the wide-field imager;
      low-contrast flat-field check.
  - name: ic443
    ra_deg: 94.25
    dec_deg: 22.53
    rationale: >-
      IC 443 (Jellyfish) supernova remnant: extended shocked-gas UV emission
      on the galactic anticentre side, a second extended-source reference.
  - name: andromeda
    ra_deg: 10.6847
    dec_deg: 41.2690
    rationale: >-
      M31: the brightest extended extragalactic FUV source; only power-
      negative (Regime 2/3) in this season, so it also exercises POWER-3/4.

  # --- Star fields for geometry (not photometric stars) --------------------
  - name: pleiades_field
    ra_deg: 56.60
    dec_deg: 24.11
    rationale: >-
      M45 cluster field: many UV-bright B stars with precise astrometry, for
      plate scale, distortion and NFI/WFI co-alignment, not photometry.
  - name: hyades_field
    ra_deg: 66.725
    dec_deg: 15.867
    rationale: >-
      Hyades cluster field: a wide astrometric pattern spanning the WFI field
      for distortion mapping.

  # --- Dark and background fields ------------------------------------------
  - name: taurus_dark_cloud
    ra_deg: 70.43
    dec_deg: 25.69
    rationale: >-
      TMC-1 in the Taurus molecular cloud: dust blocks background starlight,
      giving a near-starless dark reference at low ecliptic latitude.
  - name: background_field_south
    frame: ecliptic
    lon_deg: 60.0
    lat_deg: -20.0
    rationale: >-
      Deep-space background field (RA 62.0, Dec +0.6, b = -35): no Hipparcos
      star brighter than Hp 6 within 1.5 deg; IPH plus geocorona background
      away from Earth.
  - name: background_field_north
    frame: ecliptic
    lon_deg: 85.0
    lat_deg: 20.0
    rationale: >-
      Deep-space background field (RA 83.5, Dec +43.3): no Hipparcos star
      brighter than Hp 6 within 1.5 deg; northern counterpart of
      background_field_south.
