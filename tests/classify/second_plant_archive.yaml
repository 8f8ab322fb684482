# A test archive the model can disagree with (issue 12, item 6): a dozen one-hour yo-yo missions flown by the
# second plant (configs/plants/gazebo_tethys.yaml, pipeline/synth/second_plant.py: another hull, fins, servos and
# battery drive, internal waves, a current, a pitch-sensor bias and a pycnocline), with severe faults acting in
# that plant's terms: elevator lift down to 15 %, the elevator jammed, collisions of 20-30 N m for 2-3 s, the
# battery stuck. Every kind in at least two missions of each half of the archive (missions before and after the
# median start), so that leave-one-mission-out and the prospective split always train on the kind they score.
# No bottoming: the second plant has no seafloor. It has no surface either: a battery stuck far aft at the top
# of a climb flies it out of the water, which the ingestion's range check refuses (depth below -5 m), so the
# third mission's battery sticks at 0.4 h for 600 s (at 0.25 h for 900 s it reached -57.7 m). One vehicle (the
# plant logs as tethys). LRAUV_TEST_SEED replaces the seed.
name: classify-second-plant
seed: 20261216
settings: ../../configs/synth.yaml
mission_gap_s: 1800.0
vehicles:
  tethys: ../../configs/vehicles/tethys.yaml

deployments:
  - vehicle: tethys
    start: 2021-08-11T18:00:00Z
    missions:
      - {duration_h: 1.0, name: Science/yoyo_null, plant: ../../configs/plants/gazebo_tethys.yaml}
      - {duration_h: 1.0, name: Science/yoyo_canon, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_loss, start_h: 0.3, duration_s: 600.0, value: 0.15},
                  {kind: collision, start_h: 0.75, duration_s: 2.5, value: 25.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: battery_stuck, start_h: 0.4, duration_s: 600.0},
                  {kind: collision, start_h: 0.75, duration_s: 3.0, value: -22.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_stuck, start_h: 0.3, duration_s: 600.0, value: 0.05},
                  {kind: collision, start_h: 0.75, duration_s: 2.0, value: 28.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_loss, start_h: 0.25, duration_s: 600.0, value: 0.3},
                  {kind: battery_stuck, start_h: 0.6, duration_s: 900.0}]}
      - {duration_h: 1.0, name: Science/yoyo_canon, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_stuck, start_h: 0.25, duration_s: 600.0, value: 0.04},
                  {kind: collision, start_h: 0.7, duration_s: 2.5, value: -30.0}]}
      - {duration_h: 1.0, name: Science/yoyo_null, plant: ../../configs/plants/gazebo_tethys.yaml}
      - {duration_h: 1.0, name: Science/yoyo_front, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_loss, start_h: 0.3, duration_s: 600.0, value: 0.15},
                  {kind: collision, start_h: 0.75, duration_s: 2.5, value: -25.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: battery_stuck, start_h: 0.25, duration_s: 900.0},
                  {kind: collision, start_h: 0.75, duration_s: 3.0, value: 20.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_stuck, start_h: 0.3, duration_s: 600.0, value: 0.05},
                  {kind: collision, start_h: 0.75, duration_s: 2.5, value: 24.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_loss, start_h: 0.25, duration_s: 600.0, value: 0.2},
                  {kind: battery_stuck, start_h: 0.6, duration_s: 900.0}]}
      - {duration_h: 1.0, name: Science/yoyo_front, plant: ../../configs/plants/gazebo_tethys.yaml,
         faults: [{kind: elevator_stuck, start_h: 0.25, duration_s: 600.0, value: 0.04},
                  {kind: collision, start_h: 0.7, duration_s: 2.0, value: -27.0}]}
