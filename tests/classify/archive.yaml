# A small archive for the classifier tests (tests/classify): a dozen one-hour yo-yo missions on two vehicles,
# every fault kind in at least two missions (so that leave-one-mission-out always trains on the kind it
# scores), the long-lasting kinds with the same nominal time each (600 s a mission, bottoming as long as the
# seafloor is touched) so that no kind dominates the pooled samples, few hidden effects (calibration cost).
# Layout and units as configs/demo_archive.yaml; LRAUV_TEST_SEED replaces the seed.
name: classify-tests
seed: 20140305
settings: ../../configs/synth.yaml
mission_gap_s: 1800.0
vehicles:
  tethys: ../../configs/vehicles/tethys.yaml
  daphne: ../../configs/vehicles/daphne.yaml

deployments:
  - vehicle: tethys
    start: 2013-09-12T18:13:00Z
    missions:
      - {duration_h: 1.0, name: Science/yoyo_null}
      - {duration_h: 1.0, name: Science/yoyo_canon, faults: [{kind: bottoming, duration_s: 900.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, faults: [{kind: collision, start_h: 0.3}, {kind: collision, start_h: 0.6}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, faults: [{kind: elevator_loss, duration_s: 600.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, hidden_effects: {elevator_offset: -1.0},
         faults: [{kind: elevator_stuck, duration_s: 600.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, faults: [{kind: battery_stuck, duration_s: 600.0}]}
  - vehicle: daphne
    start: 2014-03-05T16:40:00Z
    missions:
      - {duration_h: 1.0, name: Science/yoyo_front, faults: [{kind: battery_stuck, duration_s: 600.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, faults: [{kind: collision, start_h: 0.3}, {kind: bottoming, start_h: 0.5, duration_s: 900.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, faults: [{kind: elevator_loss, start_h: 0.25, duration_s: 600.0}, {kind: collision, start_h: 0.6}]}
      - {duration_h: 1.0, name: Science/yoyo_front, faults: [{kind: elevator_stuck, start_h: 0.25, duration_s: 600.0}]}
      - {duration_h: 1.0, name: Science/yoyo_null}
      - {duration_h: 1.0, name: Science/yoyo_front, faults: [{kind: collision, start_h: 0.3}, {kind: collision, start_h: 0.6}]}
