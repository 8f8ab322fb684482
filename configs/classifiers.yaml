# Settings of the residuals and pooled fault classifiers (pipeline/classify/). The reference: §2.4-2.5, §3.3-3.4.
residuals:
  # Simulated pitch over the whole mission by staggered windows (pipeline/classify/residuals.py): a window of
  # `window_s` starts every `restart_every_s` in each run of usable samples, and every sample takes its
  # residual from the oldest window covering it, so that (after the first `restart_every_s` of a run) no
  # residual comes from a window younger than `restart_every_s`: a restart inside a fault cannot hide it.
  window_s: 480.0          # [s]; a multiple of restart_every_s
  restart_every_s: 240.0   # [s]; the reference's window length
  initial_state_fit_s: 30.0  # each window's free initial w and q are fitted to its first seconds [s]
  # The simulation is driven by the actuator *commands* (the reference's simulator "responds directly to the
  # control loop actuator commands", §4): a jammed elevator or battery then shows as a residual, which it cannot
  # when the logged (jammed) position drives the model. Each command passes through the vehicle's servo
  # (elevator_rate, elevator_limit, mass_position_rate in configs/vehicles/); where a command is not logged the
  # measured position is used.
  actuator_inputs: command # command | measured
  saturation_margin_deg: 0.5   # |elevator| within this of the vehicle's elevator_limit counts as saturated [deg]
  # Divergence: a simulated state beyond what a Tethys can do re-initialises the simulation from the measured
  # state at that sample (pipeline/classify/residuals.py, bounded_simulation); the samples it serves are
  # flagged `diverged`. Reasons for the limits:
  divergence_pitch_deg: 60.0          # the controller holds |pitch| <= 20 deg and the fins stall at 30 deg (App. B);
                                      # past 60 deg the model is outside its domain (Euler angles singular at 90)
  divergence_pitch_rate_deg_s: 20.0   # full elevator at 2 m/s turns the vehicle at a few deg/s against M_q|q|
                                      # (App. A); 20 deg/s only a runaway integration reaches
  divergence_heave_m_s: 1.0           # |w| of the yo-yos is below 0.3 m/s; 1 m/s across a 1-2 m/s hull is past stall
  divergence_pitch_residual_deg: 90.0 # beyond 90 deg the residual's size measures a runaway, not the vehicle (issue 12:
                                      # 688 deg); below it, with the simulation inside the limits above, it is still
                                      # the fault's size: a 30 deg cap cost the first-plant test archive's simulated
                                      # AUC 0.965 -> 0.940 (a bottomed or jammed vehicle is 30-60 deg off the model)
  # k-step-ahead prediction error (prediction_errors): the measured state `prediction_horizon_s` before each
  # sample, simulated to it. As long as a collision (2-4 s), short against the hydrostatic restoring (pitch
  # period about 20 s), through which a trim error of the model acts: on missions of the second plant
  # (tests/classify/second_plant_archive.yaml), whose trim the model misses by up to 30 deg, the normal-flight
  # error grew from 3.5 deg (2 s) to 13 deg (10 s), and fault/normal separation peaked at 3-4 s.
  prediction_horizon_s: 3.0           # [s]

indicators:                # name: a column of the residual frame and a transform (pipeline/classify/indicators.py)
  negative_pitch_deg: {column: pitch_deg, transform: negate}          # §3.1: negative pitch angle
  abs_pitch_residual_deg: {column: pitch_residual_deg, transform: abs}   # §3.2, Eq. 2.14: |observed - simulated|
  abs_pitch_residual_from_median_deg: {column: pitch_residual_deg, transform: abs_from_median}  # beyond the mission's
                           # static offset, a trim its calibration missed (pipeline/classify/indicators.py): on the
                           # second-plant test archive combined LOMO AUC 0.940 -> 0.958, elevator-lift loss 0.86 -> 0.91
  abs_depth_rate_residual_m_s: {column: depth_rate_residual_m_s, transform: abs}
  elevator_saturated: {column: elevator_saturated, transform: identity}
  diverged: {column: diverged, transform: identity}                   # the simulation was restarted after diverging
  since_reinit_s: {column: since_reinit_s, transform: identity}       # time since the serving simulation started [s]
  abs_pitch_prediction_error_deg: {column: pitch_prediction_error_deg, transform: abs}      # 3 s ahead
  abs_depth_rate_prediction_error_m_s: {column: depth_rate_prediction_error_m_s, transform: abs}
  abs_elevator_servo_residual_deg: {column: elevator_servo_residual_deg, transform: abs}   # logged - commanded via servo
  abs_mass_position_servo_residual_mm: {column: mass_position_servo_residual_mm, transform: abs}

indicator_sets:            # one pooled logistic classifier per set (Table 3.3: logit(y) ~ b0 + b1 x)
  empirical: [negative_pitch_deg]
  simulated: [abs_pitch_residual_deg]
  # combined takes the pitch residual beyond the mission's median, not |residual| itself: a static offset the
  # calibration missed is no fault, and where most missions have none the two are collinear, so a fold can weigh
  # their difference and alarm on the one mission that has it (second-plant archive: a fold weighed |residual|
  # +4.3 and the residual beyond the median -2.6, and 60 % of its held-out mission's normal flight, 2.6 deg off
  # the simulation throughout, alarmed; without |residual|, in-fold FPR 0.0505 -> 0.0024, LOMO AUC 0.967 -> 0.987)
  combined: [abs_pitch_residual_from_median_deg, abs_depth_rate_residual_m_s, elevator_saturated,
             diverged, since_reinit_s, abs_pitch_prediction_error_deg, abs_depth_rate_prediction_error_m_s,
             abs_elevator_servo_residual_deg, abs_mass_position_servo_residual_mm]
  predicted: [abs_pitch_prediction_error_deg, abs_depth_rate_prediction_error_m_s]   # cannot run away (3 s ahead)

fit:
  cluster_block_s: 600.0   # one mission: clusters (and cross-validation blocks) are the fault episodes and
                           # blocks of this length of normal flight [s]
  max_iterations: 200

evaluation:
  fpr_limit: 0.001         # operating point: the highest TPR at FPR <= this (FPR = FP / (FP + TN))
  detection_grace_s: 60.0  # an alarm up to this long after an episode ends still detects it, and normal
                           # samples this close after an episode are not counted as false alarms [s]
  alarm_merge_s: 30.0      # alarms closer than this are one alarm event [s]
  detection_lead_s: 10.0   # an alarm event starting up to this before an episode's labelled onset detects it (the
                           # labels are on the 0.4 s grid and a collision's first samples lead its log stamp) [s];
                           # one that started earlier was on already and does not
  bootstrap_replicates: 1000   # mission-block bootstrap of AUC, TPR and false alarms per 24 h (missions drawn with
                               # replacement: samples of one mission are autocorrelated, missions are not)
  bootstrap_seed: 20140305     # seed of the bootstrap's numpy generator
  isolation_c: 1.0             # inverse L2 strength of the isolation's multinomial logit (standardised signatures;
                               # a dozen episodes per kind: keep it regularised)
  isolation_min_window_s: 20.0 # a detected episode's signature spans its alarm event, at least this long [s]: a
                               # collision's alarm lasts a few samples, too few for a correlation
  sigmoid_bins: 40         # bins of the indicator in the Figure 7 style plot

mlflow:
  experiment: lrauv-fault-detection
  experiment_description: >-
    Pooled logistic fault classifiers of Tethys-class LRAUV flight (Raanan et al. 2014, Table 3.3), one per
    indicator set, refitted on the residuals of every evaluated mission and compared leave-one-mission-out.
    Runs are named <indicator set> · <missions> · <training set digest>; the registered models are
    lrauv-fault-<indicator set>, the version to use is @champion.
  input_example_rows: 6     # training rows logged as each model's input example (half fault rows, where there are any)
  model_name: "lrauv-fault-{indicator_set}"
  tracking_uri: "sqlite:///{cwd}/data/mlflow/mlflow.db"       # {cwd}: the working directory
  tracking_uri_env: LRAUV_FDD_MLFLOW_URI                       # overrides tracking_uri when set
  champion_alias: champion
  challenger_tag: challenger
  auc_tolerance: 0.0       # the new version takes the alias if its AUC >= champion's - this
