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

indicators:                # name: a column of the residual frame and a transform (identity, negate, abs)
  negative_pitch_deg: {column: pitch_deg, transform: negate}          # §3.1: negative pitch angle
  abs_pitch_residual_deg: {column: pitch_residual_deg, transform: abs}   # §3.2, Eq. 2.14: |observed - simulated|
  abs_depth_rate_residual_m_s: {column: depth_rate_residual_m_s, transform: abs}
  elevator_saturated: {column: elevator_saturated, transform: identity}

indicator_sets:            # one pooled logistic classifier per set (Table 3.3: logit(y) ~ b0 + b1 x)
  empirical: [negative_pitch_deg]
  simulated: [abs_pitch_residual_deg]
  combined: [abs_pitch_residual_deg, abs_depth_rate_residual_m_s, elevator_saturated]

fit:
  cluster_block_s: 600.0   # one mission: clusters (and cross-validation blocks) are the fault episodes and
                           # blocks of this length of normal flight [s]
  max_iterations: 200

evaluation:
  fpr_limit: 0.001         # operating point: the highest TPR at FPR <= this (FPR = FP / (FP + TN))
  detection_grace_s: 60.0  # an alarm up to this long after an episode ends still detects it, and normal
                           # samples this close after an episode are not counted as false alarms [s]
  alarm_merge_s: 30.0      # alarms closer than this are one alarm event [s]
  sigmoid_bins: 40         # bins of the indicator in the Figure 7 style plot

mlflow:
  experiment: lrauv-fault-detection
  model_name: "lrauv-fault-{indicator_set}"
  tracking_uri: "sqlite:///{cwd}/data/mlflow/mlflow.db"       # {cwd}: the working directory
  tracking_uri_env: LRAUV_FDD_MLFLOW_URI                       # overrides tracking_uri when set
  champion_alias: champion
  challenger_tag: challenger
  auc_tolerance: 0.0       # the new version takes the alias if its AUC >= champion's - this
