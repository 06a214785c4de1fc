# Study: how good must navigation be for a formation? (run: auvsim study THIS_FILE --out DIR)
#
# Every vehicle dead reckons from a DVL and a heading sensor, and steers by what it believes; the
# frames carry beliefs, so a follower's formation error mixes its own navigation error with its
# leader's. Navigation quality levels (the same on every vehicle; the drift column is the expected
# error growth from the constant errors, hypot(scale sigma, bias sigma), per distance travelled):
#
#   perfect       zero errors (gives exactly the run of perfect navigation)
#   ins           navigation-grade INS + DVL: scale 0.1 %, bias 0.05 deg, noise 0.01 deg, 3 mm/s  (~0.13 %)
#   dvl-compass   DVL + good compass: scale 0.2 %, bias 0.3 deg, noise 0.5 deg, 1 cm/s            (~0.56 %)
#   dvl-poor      DVL + poorly calibrated compass: scale 0.5 %, bias 2 deg, noise 1 deg, 2 cm/s   (~3.5 %)
#
# Fixes: USBL. The leader gets them from a surface station at the start point (out of band) and the
# followers from the leader over the acoustic link (late, lost or collided like any frame), every
# `fix interval` seconds, 1 % of slant range + 0.5 m (1 sigma per axis).
#
# Seeds: the mission's seed (100) + 0 .. seeds-1; the seed draws each vehicle's constant errors, its
# white noise and the channel's jitter.
name: navigation
description: >
  RMS formation error (true, and as the followers believed it) of two REMUS 100 followers on
  lawnmower legs against the quality of every vehicle's dead reckoning and the interval of USBL
  fixes, and with or without fusing the acoustic range to the leader into the leader estimate.
mission: lawnmower_navigation.yaml
seeds: 4
metric: mean.rms_position_error_m
labels:
  quality: navigation quality
  fixes: USBL fix interval
  fusion: range fusion
definitions:
  quality: &quality
    levels:
      perfect: {}
      ins: {vehicles.role=follower.navigation.dvl_scale_sigma: 0.001, vehicles.role=follower.navigation.heading_bias_sigma: 0.05deg,
            vehicles.role=follower.navigation.heading_noise: 0.01deg, vehicles.role=follower.navigation.dvl_noise_mps: 0.003,
            vehicles.leader.navigation.dvl_scale_sigma: 0.001,
            vehicles.leader.navigation.heading_bias_sigma: 0.05deg,
            vehicles.leader.navigation.heading_noise: 0.01deg, vehicles.leader.navigation.dvl_noise_mps: 0.003}
      dvl-compass: {vehicles.role=follower.navigation.dvl_scale_sigma: 0.002, vehicles.role=follower.navigation.heading_bias_sigma: 0.3deg,
                    vehicles.role=follower.navigation.heading_noise: 0.5deg, vehicles.role=follower.navigation.dvl_noise_mps: 0.01,
                    vehicles.leader.navigation.dvl_scale_sigma: 0.002,
                    vehicles.leader.navigation.heading_bias_sigma: 0.3deg,
                    vehicles.leader.navigation.heading_noise: 0.5deg,
                    vehicles.leader.navigation.dvl_noise_mps: 0.01}
      dvl-poor: {vehicles.role=follower.navigation.dvl_scale_sigma: 0.005, vehicles.role=follower.navigation.heading_bias_sigma: 2deg,
                 vehicles.role=follower.navigation.heading_noise: 1deg, vehicles.role=follower.navigation.dvl_noise_mps: 0.02,
                 vehicles.leader.navigation.dvl_scale_sigma: 0.005,
                 vehicles.leader.navigation.heading_bias_sigma: 2deg,
                 vehicles.leader.navigation.heading_noise: 1deg, vehicles.leader.navigation.dvl_noise_mps: 0.02}
sweeps:
  - name: fixes
    title: Formation error against navigation quality and the USBL fix interval (no range fusion)
    grid:
      quality: *quality
      fixes:
        levels:
          - {label: none, coords: {fix_interval_s: 0}, set: {}}
          - {label: 60 s, coords: {fix_interval_s: 60},
             set: {vehicles.leader.navigation.fixes.usbl.interval_s: 60,
                   vehicles.role=follower.navigation.fixes.usbl.source: leader,
                   vehicles.role=follower.navigation.fixes.usbl.interval_s: 60}}
          - {label: 20 s, coords: {fix_interval_s: 20},
             set: {vehicles.leader.navigation.fixes.usbl.interval_s: 20,
                   vehicles.role=follower.navigation.fixes.usbl.source: leader,
                   vehicles.role=follower.navigation.fixes.usbl.interval_s: 20}}
    figures:
      - {name: navigation_error_vs_quality, x: quality, hue: fixes, log_y: true,
         title: "RMS formation error against navigation quality (mean and 95 % CI over seeds)"}
    # A row per grid point: the other metrics depend on the fixes too.
    table: {rows: [quality, fixes],
            also: [run.believed_rms_position_error_m, run.nav_rms_error_m, run.nav_error_per_distance]}
  - name: fusion
    title: Formation error with and without fusing the range to the leader (no fixes)
    grid:
      quality: *quality
      fusion:
        levels:
          "off": {}
          "on": {vehicles.role=follower.estimator.fuse_range: true}
    figures:
      - {name: navigation_range_fusion, x: quality, hue: fusion, log_y: true,
         title: "RMS formation error with and without range fusion (no fixes; mean and 95 % CI)"}
    table: {rows: [quality, fusion],
            also: [mean.rms_range_error_m, run.believed_rms_position_error_m, run.nav_rms_error_m]}
