# Study: how the formation error grows as the acoustic link degrades (run: auvsim study THIS_FILE --out DIR).
#
# The paper assumes the leader's pose reaches the follower at every control step. Over an acoustic
# link it arrives once per TDMA cycle, late, and sometimes not at all. This study measures the RMS
# slot error of two REMUS 100 followers on lawnmower legs (lawnmower_remus.yaml) as the link gets
# worse, for the paper's estimator (eq. 5 over real timestamps), the naive `hold` (last sample), a
# constant-turn-rate Kalman filter, and the Desai et al. (1998) separation-bearing controller (fed by
# the paper's estimator) in place of the improved l-alpha controller.
#
# Seeds: the mission's seed (100) + 0 .. seeds-1 for every grid point. Randomness comes from the
# channel (jitter 0.1 s, the loss draws).
#
# Gilbert-Elliott levels: good-state loss 0.03 (success 0.97), bad-state loss 0.58 (success 0.42),
# bad -> good 0.1 per frame (a burst lasts 10 frames = 20 s at the 2 s cycle); good -> bad is chosen
# for the wanted mean loss m: bad fraction b = (m - 0.03) / (0.58 - 0.03), p_good_to_bad = 0.1 b / (1 - b)
# (DESERT Underwater's sea-trial-like Gilbert-Elliott samples: good-state success about 0.97, bad-state
# 0.42-0.81, sojourns of seconds to a minute).
name: link-degradation
description: >
  RMS formation error of two REMUS 100 followers (line abreast, 8 m, lawnmower legs with two 180 degree
  turns of 40 m radius, 300 s) as the acoustic link degrades: TDMA cycle 1-8 s without loss; Bernoulli
  loss 0-30 % and Gilbert-Elliott bursts of equal mean loss at a 2 s cycle. Compared: the paper's
  estimator, hold, Kalman (all with the l-alpha controller) and the Desai controller.
mission: lawnmower_remus.yaml
seeds: 5
metric: mean.rms_position_error_m
labels:
  channel.tdma.cycle_s: TDMA cycle (s)
  method: estimator / controller
  loss_model: loss model
  mean_loss: mean frame loss (fraction of frames)
definitions:
  methods: &methods
    levels:
      paper: {vehicles.role=follower.estimator.kind: paper, vehicles.role=follower.controller.kind: lalpha}
      hold: {vehicles.role=follower.estimator.kind: hold, vehicles.role=follower.controller.kind: lalpha}
      kalman: {vehicles.role=follower.estimator.kind: kalman, vehicles.role=follower.controller.kind: lalpha}
      desai: {vehicles.role=follower.estimator.kind: paper, vehicles.role=follower.controller: {kind: desai}}
  ge: &ge {channel.loss.model: gilbert_elliott, channel.loss.loss_good: 0.03, channel.loss.loss_bad: 0.58,
           channel.loss.p_bad_to_good: 0.1}
sweeps:
  - name: cycle
    title: Formation error against the TDMA cycle (no loss)
    grid:
      channel.tdma.cycle_s: [1, 2, 4, 6, 8]
      method: *methods
    figures:
      - {name: error_vs_cycle, x: channel.tdma.cycle_s, hue: method, log_y: true,
         title: "RMS formation error against the TDMA cycle (no loss; mean and 95 % CI over seeds)"}
    table: {rows: [channel.tdma.cycle_s], columns: method, also: [mean.mean_age_of_information_s]}
  - name: loss
    title: Formation error against frame loss at a 2 s cycle, independent (Bernoulli) and bursty (Gilbert-Elliott)
    set: {channel.tdma.cycle_s: 2}
    grid:
      channel:
        label: loss
        levels:
          - {label: bernoulli-0, coords: {loss_model: bernoulli, mean_loss: 0.0},
             set: {channel.loss.model: bernoulli, channel.loss.p: 0.0}}
          - {label: bernoulli-0.05, coords: {loss_model: bernoulli, mean_loss: 0.05},
             set: {channel.loss.model: bernoulli, channel.loss.p: 0.05}}
          - {label: bernoulli-0.1, coords: {loss_model: bernoulli, mean_loss: 0.1},
             set: {channel.loss.model: bernoulli, channel.loss.p: 0.1}}
          - {label: bernoulli-0.2, coords: {loss_model: bernoulli, mean_loss: 0.2},
             set: {channel.loss.model: bernoulli, channel.loss.p: 0.2}}
          - {label: bernoulli-0.3, coords: {loss_model: bernoulli, mean_loss: 0.3},
             set: {channel.loss.model: bernoulli, channel.loss.p: 0.3}}
          - {label: ge-0.1, coords: {loss_model: gilbert_elliott, mean_loss: 0.1},
             set: {<<: *ge, channel.loss.p_good_to_bad: 0.01458}}
          - {label: ge-0.2, coords: {loss_model: gilbert_elliott, mean_loss: 0.2},
             set: {<<: *ge, channel.loss.p_good_to_bad: 0.04474}}
          - {label: ge-0.3, coords: {loss_model: gilbert_elliott, mean_loss: 0.3},
             set: {<<: *ge, channel.loss.p_good_to_bad: 0.09643}}
      method: *methods
    figures:
      - {name: error_vs_loss, x: mean_loss, hue: method, panel: loss_model, log_y: true,
         title: "RMS formation error against frame loss (2 s cycle; mean and 95 % CI over seeds)"}
      - {name: bursty_vs_bernoulli, x: mean_loss, hue: loss_model, panel: method, log_y: true,
         title: "Bursty (Gilbert-Elliott) against independent (Bernoulli) loss at equal mean loss"}
    table: {rows: [loss_model, mean_loss], columns: method, also: [run.packet_delivery_ratio]}
