# Study: at what spacing does the acoustic link lose the formation? (run: auvsim study THIS_FILE --out DIR)
#
# A REMUS 100 follower holds line abreast at l_d from its leader on a gently bending leg
# (spacing_remus.yaml), over a physical acoustic channel (channel.propagation.model: physical): each
# reception's SNR follows from the range (spreading + absorption), the ambient noise in the modem's
# band and the modem; the frame is lost below the detection threshold or by its frame error rate.
# Swept: the spacing (50 m to 5 km), two modem presets (DESERT's BPSK sample, UnetStack's
# BasicAcousticChannel defaults with a 185 dB source and Rician fading) and two noise conditions:
#   calm:  DESERT's shipping 0.5, no wind; UnetStack's 60 dB re 1 uPa/sqrt(Hz)
#   noisy: shipping 1 and a 10 m/s wind (four-component spectrum); 70 dB flat
# `auvsim link-budget --preset NAME --ranges ...` gives the budget behind each curve.
#
# Seeds: the mission's seed (300) + 0 .. seeds-1; the randomness is the link's (bit errors, fading).
name: spacing-physical
description: >
  Formation error and packet delivery ratio of a REMUS 100 follower against its spacing from the leader
  (50 m - 5 km, line abreast, 300 s leg bending 1.8 degrees) over a physical acoustic link: DESERT's
  BPSK sample and UnetStack's basic channel, each in calm and noisy water.
mission: spacing_remus.yaml
seeds: 2
metric: mean.rms_position_error_m
labels:
  spacing_m: spacing (m)
  preset: modem preset
  noise: ambient noise
definitions:
  spacing: &spacing
    levels:
          - {label: '50', coords: {spacing_m: 50},
             set: {vehicles.f1.initial.y: 50, vehicles.f1.formation.l_d: 50}}
          - {label: '250', coords: {spacing_m: 250},
             set: {vehicles.f1.initial.y: 250, vehicles.f1.formation.l_d: 250}}
          - {label: '500', coords: {spacing_m: 500},
             set: {vehicles.f1.initial.y: 500, vehicles.f1.formation.l_d: 500}}
          - {label: '750', coords: {spacing_m: 750},
             set: {vehicles.f1.initial.y: 750, vehicles.f1.formation.l_d: 750}}
          - {label: '1000', coords: {spacing_m: 1000},
             set: {vehicles.f1.initial.y: 1000, vehicles.f1.formation.l_d: 1000}}
          - {label: '1750', coords: {spacing_m: 1750},
             set: {vehicles.f1.initial.y: 1750, vehicles.f1.formation.l_d: 1750}}
          - {label: '2250', coords: {spacing_m: 2250},
             set: {vehicles.f1.initial.y: 2250, vehicles.f1.formation.l_d: 2250}}
          - {label: '2500', coords: {spacing_m: 2500},
             set: {vehicles.f1.initial.y: 2500, vehicles.f1.formation.l_d: 2500}}
          - {label: '2750', coords: {spacing_m: 2750},
             set: {vehicles.f1.initial.y: 2750, vehicles.f1.formation.l_d: 2750}}
          - {label: '3000', coords: {spacing_m: 3000},
             set: {vehicles.f1.initial.y: 3000, vehicles.f1.formation.l_d: 3000}}
          - {label: '3250', coords: {spacing_m: 3250},
             set: {vehicles.f1.initial.y: 3250, vehicles.f1.formation.l_d: 3250}}
          - {label: '3500', coords: {spacing_m: 3500},
             set: {vehicles.f1.initial.y: 3500, vehicles.f1.formation.l_d: 3500}}
          - {label: '4000', coords: {spacing_m: 4000},
             set: {vehicles.f1.initial.y: 4000, vehicles.f1.formation.l_d: 4000}}
          - {label: '5000', coords: {spacing_m: 5000},
             set: {vehicles.f1.initial.y: 5000, vehicles.f1.formation.l_d: 5000}}
sweeps:
  - name: spacing
    title: Formation error and delivery ratio against spacing, two presets, two noise conditions
    grid:
      spacing: *spacing
      # One axis for preset and noise: each preset's noise model has its own fields (DESERT's
      # four-component spectrum: shipping, wind; UnetStack's flat level), and a field the model in
      # force does not read is an error.
      link:
        levels:
          - {label: desert_bpsk-calm, coords: {preset: desert_bpsk, noise: calm},
             set: {channel.preset: desert_bpsk, channel.propagation.noise.shipping: 0.5,
                   channel.propagation.noise.wind_mps: 0}}
          - {label: desert_bpsk-noisy, coords: {preset: desert_bpsk, noise: noisy},
             set: {channel.preset: desert_bpsk, channel.propagation.noise.shipping: 1,
                   channel.propagation.noise.wind_mps: 10}}
          - {label: unetstack_basic-calm, coords: {preset: unetstack_basic, noise: calm},
             set: {channel.preset: unetstack_basic, channel.propagation.noise.level_db: 60}}
          - {label: unetstack_basic-noisy, coords: {preset: unetstack_basic, noise: noisy},
             set: {channel.preset: unetstack_basic, channel.propagation.noise.level_db: 70}}
    figures:
      - {name: spacing_pdr, x: spacing_m, hue: noise, panel: preset, metric: run.packet_delivery_ratio,
         title: "Packet delivery ratio against spacing (mean and 95 % CI over seeds)"}
      - {name: spacing_error, x: spacing_m, hue: noise, panel: preset, log_y: true,
         title: "RMS formation error against spacing (mean and 95 % CI over seeds)"}
    table: {rows: [preset, spacing_m], columns: noise}
