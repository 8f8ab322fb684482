# Settings of the per-mission calibration and diagnosis (pipeline/calibrate.py, pipeline/diagnose/).
windows:
  length_s: 60.0           # multiple-shooting window. The reference used 240 s, but open loop a vehicle with
                           # weak fins is barely stable at speed: over 240 s the simulation's response to input
                           # and initial-state errors grows, and the fit prefers a more stable model (a lift
                           # slope of 0.57 came out 0.655 with 240 s, 0.59 with 60 s, on a synthesised mission)
  min_length_s: 30.0       # short logs: the window is halved (down to this) until min_windows fit
  min_windows: 4           # fewer fitted windows than this and no cause is named (no cross-validation)
  burn_in_s: 8.0           # first seconds of each window left out of the cost (the free initial w and q do the rest)
  min_depth_m: 2.0         # shallower is "at the surface"
  min_speed_m_s: 0.3       # slower and the fin model (and the vehicle) do not fly
  max_abs_pitch_deg: 60.0
  heldout_every: 4         # every 4th usable window is held out of fitting and selection, for the gain (held-out
                           # windows are judged by the trimming, never fitted by it)
  max_fit_s: 7200.0        # the fitted windows (evenly spread) cover at most this much flight [s], for speed. On four
                           # 6 h first-plant missions 7200 named the same causes as 14400 (estimates within 4 %) in a
                           # third less CPU; on a 6 h second-plant mission (python -m pipeline.bench identify) the
                           # identified model held out 0.40 deg with 7200 against 0.44 deg with 14400, in 25 s CPU
                           # against 46 s

trimming:                  # windows judged by their own residual, never by the fault catalogue (which only scores)
  coverage: 0.5            # every extension is fitted at once on all fitted windows, then on this fraction of them,
                           # those the last fit fits best (least trimmed squares: up to half the windows may be
                           # faulty and the fit holds)
  max_fit_windows: 20      # at most this many (evenly spread) enter each of those fits, for speed: 2-6 s CPU a 2 h
                           # mission with 20 (4-14 s with 40), the same windows dropped on the missions below
  max_rounds: 2            # refits on the best-fitting fraction until it no longer changes
  limit_mads: 10.0         # a window whose residual RMS (noise units) lies more than this many scaled MADs above
                           # the fitted windows' median (both of the windows within the limit, iterated) is not
                           # normal flight. On 2 h synthesised missions with each hidden effect at the top of its
                           # range and no fault, normal windows reached 9.6 MADs; windows inside an elevator-lift
                           # loss (lift 0.2-0.42), a collision or a seafloor lay 14.6 MADs out and beyond (7.8 where
                           # an elevator offset of 2.7 deg hid part of a lift loss to 0.31). A jammed elevator or a
                           # stuck battery is logged as it acts and leaves no residual here: calibration on it is
                           # calibration on consistent data

inputs:
  speed_smoothing_s: 10.0  # centred moving average of the logged speed before it is forced (it is noisy)
  initial_state_smoothing_s: 2.0  # the same for w (from the depth rate) and q, which start each window: the
                           # free initial states correct them only to first order

noise_floor:               # lower bounds on the estimated measurement noise used as residual weights
  pitch_deg: 0.05
  depth_rate_m_s: 0.005

fit:
  loss: soft_l1
  f_scale: 3.0             # in noise units
  starts: 3                # starting points strictly inside the bounds
  free_initial_states: [w, q]   # per window, by variable projection (w is not measured, q is differentiated)
  initial_state_step: {w: 0.005, q: 0.002}   # [m/s], [rad/s] perturbations that find their directions
  max_nfev: 40
  xtol: 1.0e-5             # least_squares stops once its step is below this times |x| (SI extensions of order
                           # one): far below every jacobian_step; scipy's 1e-8 spent ~5 rejected simulations per
                           # fit at the minimum shrinking its trust region (6 h missions: 23 -> 15 s CPU each)
  projection_refresh_tolerance: 0.01  # a fit holds the initial-state directions where it starts (finding them
                           # costs two simulations per residual); refreshed where it ends, a cost that moves
                           # by more than this fraction sends it round once more from there
  diverged_residual: 1.0e+6 # [noise units] a window whose simulation diverges (overflow or NaN) has its residual
                           # held at +/- this; no physical error comes near (180 deg of pitch is 3.6e3 at the
                           # 0.05 deg floor, 5 m/s of depth rate 1e3 at 0.005 m/s), so no sane window is touched
  jacobian_step:           # forward-difference step of each extension, in its own unit
    elevator_offset: 0.02
    elevator_backlash: 0.05
    elevator_lag: 0.05
    buoyancy_offset: 0.01
    cg_x_offset: 0.00005
    pitch_damping_scale: 0.02
    lift_slope_scale: 0.01

bounds:                    # in each extension's unit
  elevator_offset: [-5.0, 5.0]
  elevator_backlash: [0.0, 4.0]
  elevator_lag: [0.0, 3.0]
  buoyancy_offset: [-2.0, 2.0]
  cg_x_offset: [-0.01, 0.01]
  pitch_damping_scale: [0.2, 4.0]
  lift_slope_scale: [0.2, 4.0]

selection:
  min_t: 3.0               # across-window t statistic of the cross-validated error reduction
  min_relative_gain: 0.05  # and at least this fraction of the current cross-validated error
  refit_top: 3             # candidates refitted nonlinearly per round (ranked by a linearised score)
  refit_top_pairs: 1       # pairs of those refitted when no single one passes (ranked the same way)
  max_causes: 4            # selection stops here: each further round costs several fits of many parameters
  timing_resolution_s: 0.4 # logged controls are timed to within one log cycle: a uniform error of this
                           # full width enters every interval through each estimate's sensitivity to a delay
  pitch_sensor_sd_deg: 0.5 # s.d. of the attitude sensor's pitch bias relative to the one the vehicle file's model
                           # was fitted with (ours: AHRS alignment is repeatable to a few tenths of a degree between
                           # deployments, and no public Tethys figure states it). It enters every interval through
                           # each estimate's sensitivity to a pitch offset; a cause whose interval then holds its
                           # neutral value is not told apart from the sensor's bias, and is not named
  model_form_fraction: 0.02  # s.d. of the model-form error common to all windows, as a fraction of the
                           # estimate's departure from neutral: on synthesised missions the estimator's
                           # simplifications (forced smoothed speed, smoothed initial states, 2.5 Hz controls)
                           # bias estimates by up to ~3 % (a weak lift slope most); without this allowance 4 of
                           # 27 hidden-effect draws (3 seeds) fell outside their intervals, with it none
  equivalence_correlation: 0.9
  equivalence_gain_fraction: 0.8   # a swap that keeps this much of the gain is not told apart

separating_data:           # what would tell two causes apart, for the report
  cg_x_offset+elevator_offset: "speed variation: the elevator moment grows with u^2, the x_G moment does not"
  buoyancy_offset+cg_x_offset: "depth rate and battery moves: buoyancy changes the heave velocity, x_G does not"
  elevator_offset+lift_slope_scale: "elevator excursions of both signs around zero"
  buoyancy_offset+elevator_offset: "depth rate and speed variation"
  elevator_lag+pitch_damping_scale: "fast elevator reversals: a lag peaks the residual-elevator cross-correlation off zero lag"
  elevator_backlash+elevator_lag: "elevator reversals at different rates: backlash depends on direction, lag on rate"
  elevator_backlash+elevator_offset: "elevator moving in both directions: backlash flips sign with the direction"
