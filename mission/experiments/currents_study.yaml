# Study: formation error and leader cross-track error against the speed of a current across the leg
# (run: auvsim study THIS_FILE --out DIR). See docs/currents.md.
#
# Grid: cross-current 0 to 0.5 m/s (beside the 1.5 m/s formation: crab angles up to 19.5 degrees) x
# leader guidance (los, ilos) x link (perfect: every pose every tick; tdma_psk: the base mission's
# Micro-Modem PSK link, 2 s cycle, 0.1 s jitter). Seeds: the mission's seed (500) + 0 .. seeds-1 for
# every point; randomness comes from the link's jitter (the perfect link has none, so its CIs are 0).
name: currents
description: >
  RMS formation error of two REMUS 100 followers and RMS cross-track error of their leader on a
  straight leg in a uniform cross-current of 0 to 0.5 m/s, for LOS and ILOS leader guidance, over a
  perfect link and a TDMA PSK link.
mission: cross_current.yaml
seeds: 3
metric: mean.rms_position_error_m
labels:
  environment.current.speed: cross-current (m/s)
  guidance: leader guidance
  link: link
definitions:
  speeds: &speeds [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
  guidance: &guidance
    levels:
      los: {vehicles.leader.guidance: los}
      ilos: {vehicles.leader.guidance: ilos}
  link: &link
    levels:
      perfect: {channel: perfect}
      tdma_psk: {}
sweeps:
  - name: cross_current
    title: Formation and leader path errors against the cross-current
    grid:
      environment.current.speed: *speeds
      guidance: *guidance
      link: *link
    figures:
      - {name: formation_error_vs_current, x: environment.current.speed, hue: guidance, panel: link,
         title: "RMS formation error against the cross-current (mean and 95 % CI over seeds)"}
      - {name: cross_track_vs_current, x: environment.current.speed, hue: guidance, panel: link,
         metric: run.leader_rms_cross_track_error_m,
         title: "Leader RMS cross-track error against the cross-current"}
    table: {rows: [link, environment.current.speed], columns: guidance,
            each: [run.leader_rms_cross_track_error_m]}
