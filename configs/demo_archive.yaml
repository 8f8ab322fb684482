# The bundled demo archive: `lrauv-fdd synth` writes it (pipeline/synth/definition.py, synthesise_archive).
#
# Twelve yo-yo missions of 2-4 h on two vehicles, every fault kind and every hidden effect at least once,
# some missions without any. Paths are relative to this file. Per mission:
#   duration_h       mission length [h]; missions of a deployment follow each other `mission_gap_s` apart
#   hidden_effects   `none` (default), `draw` (every effect by its prior in synth.yaml), or a mapping of
#                    effect -> value (ModelExtensions units: deg, s, kg, m, -) or -> `draw` (present, value drawn)
#   faults           a list of {kind, start_h, duration_s, value}; what is left out is drawn (synth.yaml `faults`)
#   plant            a second-plant file (e.g. plants/gazebo_tethys.yaml): flown by pipeline/synth/second_plant.py
#                    instead of the vehicle model, one hidden effect at most, faults but no bottoming (no seafloor)
name: demo
seed: 20130912
settings: synth.yaml
mission_gap_s: 1800.0
vehicles:
  tethys: vehicles/tethys.yaml
  daphne: vehicles/daphne.yaml

deployments:
  - vehicle: tethys
    start: 2013-09-12T18:13:00Z
    missions:
      - {duration_h: 3.0, name: Science/yoyo_null}
      - {duration_h: 2.5, name: Science/yoyo_canon, hidden_effects: {elevator_offset: -1.0},
         faults: [{kind: bottoming}]}
      - {duration_h: 3.5, name: Science/yoyo_canon, hidden_effects: draw, faults: [{kind: elevator_stuck}]}
      - {duration_h: 2.0, name: Science/yoyo_canon, hidden_effects: {elevator_lag: 0.8},
         faults: [{kind: collision}, {kind: collision}]}
      - {duration_h: 4.0, name: Science/yoyo_canon, hidden_effects: draw, faults: [{kind: elevator_loss}]}
      - {duration_h: 3.0, name: Science/yoyo_canon, hidden_effects: {cg_x_offset: 0.0015},
         faults: [{kind: battery_stuck}]}

  - vehicle: daphne
    start: 2014-03-05T16:40:00Z
    missions:
      - {duration_h: 3.0, name: Science/yoyo_front, hidden_effects: {lift_slope_scale: 0.8, pitch_damping_scale: 1.8}}
      - {duration_h: 2.5, name: Science/yoyo_front, hidden_effects: {elevator_backlash: 1.5},
         faults: [{kind: collision, start_h: 1.2, duration_s: 3.0, value: -20.0}]}
      - {duration_h: 3.0, name: Science/yoyo_front, hidden_effects: draw, faults: [{kind: bottoming}]}
      - {duration_h: 3.5, name: Science/yoyo_front, hidden_effects: {buoyancy_offset: 0.3},
         faults: [{kind: battery_stuck}, {kind: elevator_stuck}]}
      - {duration_h: 2.0, name: Science/yoyo_front, hidden_effects: {elevator_offset: draw, elevator_lag: draw},
         faults: [{kind: elevator_loss}]}
      - {duration_h: 4.0, name: Science/yoyo_front, hidden_effects: draw,
         faults: [{kind: collision}, {kind: elevator_loss}, {kind: bottoming}]}
