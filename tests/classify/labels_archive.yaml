# A small archive for the label comparison (issue 12, item 2: calibration that does not need the labels):
# three one-hour tethys missions, one with a loss of elevator lift and a hidden elevator offset, one with a
# collision and a seafloor, one without a fault (which the comparison leaves alone: with nothing to rule out, the
# labelled calibration is the same computation). The faults' sizes and times and the offset are drawn from
# configs/synth.yaml; LRAUV_TEST_SEED replaces the seed.
name: classify-labels
seed: 20261217
settings: ../../configs/synth.yaml
mission_gap_s: 1800.0
vehicles:
  tethys: ../../configs/vehicles/tethys.yaml

deployments:
  - vehicle: tethys
    start: 2015-05-20T17:00:00Z
    missions:
      - {duration_h: 1.0, name: Science/yoyo_canon, hidden_effects: {elevator_offset: draw},
         faults: [{kind: elevator_loss, duration_s: 1200.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, faults: [{kind: collision, start_h: 0.3}, {kind: bottoming, start_h: 0.5, duration_s: 900.0}]}
      - {duration_h: 1.0, name: Science/yoyo_null}
