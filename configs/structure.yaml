# Structural identification (pipeline/diagnose/structure.py) and the adequacy verdict
# (pipeline/diagnose/adequacy.py).
#
# Every coefficient is a key of the vehicle YAML (configs/vehicles/*.yaml, names as in
# pipeline/vehicle/coefficients.py), in its SI unit. The prior's centre is always the vehicle file's value;
# `prior_sd` is its spread, `bounds` are wide enough for another vehicle of this class, `step` is the
# forward-difference step of the Jacobian. "Table 3.1" and "App. A/B" are the reference (B. Y. Raanan,
# "Fault detection for long-duration AUV missions with minimal human intervention", MBARI internship report,
# 2014); "notes" are the project's notes on diagnosis methods behind configs/calibration.yaml.
#
# Not in this catalogue: the attitude sensor's pitch_sensor_bias (a vehicle-file key the fit can free). From one
# log it is told apart from an elevator offset through the depth rate (tests/diagnose/test_pitch_sensor_bias.py),
# but on second-plant missions, with internal waves in the depth rate, it traded with x_G and the trim: fitted here
# (prior sd 1 deg) it came out 1.04 deg [0.72, 1.37] against the plant's 0.56 on a 6 h mission and pulled M_uw to -80
# (-4.4 without it); on twenty 2 h missions it moved no held-out RMSE by more than 0.22x the floor, and 14 of 20
# stayed within 1.5x, as without it.
coefficients:
  Muw:
    prior_sd: 105.0
    bounds: [-300.0, 400.0]
    step: 2.0
    source: "hull lift and Munk moment from empirical formulas: MBARI's refits moved such coefficients 2-10x (notes), so sd = |App. A value|"
  Zuw:
    prior_sd: 24.0
    bounds: [-150.0, 100.0]
    step: 1.0
    source: "hull lift from empirical formulas: sd = |App. A value|, as Muw"
  Muq:
    prior_sd: 61.0
    bounds: [-300.0, 200.0]
    step: 2.0
    source: "added-mass cross term and fin lift from empirical formulas: sd = |App. A value|, as Muw"
  Zuq:
    prior_sd: 9.0
    bounds: [-100.0, 100.0]
    step: 1.0
    source: "added-mass cross term and fin lift: sd = |App. A value|, as Muw"
  Mqq:
    prior_sd: 411.0
    bounds: [-2500.0, -20.0]
    step: 10.0
    source: "Table 3.1: the reference's own fit moved M_qq by 411 kg m2 (-632.7 to -221.7)"
  Mqdot:
    prior_sd: 17.0
    bounds: [-150.0, 0.0]
    step: 1.0
    source: "added mass from strip theory: half of the App. A value (added inertia of slender hulls is known to tens of percent)"
  Zww:
    prior_sd: 300.0
    bounds: [-3000.0, -50.0]
    step: 10.0
    source: "cross-flow drag from an assumed drag coefficient: half of the App. A value"
  fin_lift_slope:
    prior_sd: 2.0
    bounds: [1.0, 12.0]
    step: 0.05
    source: "Table 3.1: the reference's fit moved dCL by 2.01 /rad (4.13 to 6.14)"
  fin_x:
    prior_sd: 0.3
    bounds: [-1.6, -0.2]
    step: 0.01
    source: "App. A measures x_fin to the elevator axle; the centre of pressure of another fin design may sit some 0.3 m from it on a 2.3 m hull"
  fin_stall_angle:
    prior_sd: 0.15
    bounds: [0.08, 0.8]
    step: 0.01
    source: "robsFins.m stalls at 30 deg; low-aspect-ratio fins stall anywhere from about 10 to 35 deg (0.15 rad)"
  fin_lift_kept_past_stall:
    prior_sd: 0.5
    bounds: [0.0, 1.2]
    step: 0.02
    source: "robsFins.m keeps no lift past the stall (0, the file's value); low-aspect-ratio fins stall gently and keep much of their lift (a LiftDrag fin all of it, 1), so half of that either way. The stall is the angle of the largest lift, so at most all of it; the bound lies beyond, so that a fin that keeps it all is not at a bound"
  fin_lift_slope_past_stall:
    prior_sd: 2.0
    bounds: [-6.0, 0.0]
    step: 0.05
    source: "robsFins.m: 0 (no lift to follow); a stalled fin loses what it keeps over some 30 deg, a slope of 1-2 /rad, so 2. Past the angle of the largest lift the lift never grows"
  x_g_fixed:
    prior_sd: 0.002
    bounds: [-0.02, 0.02]
    step: 0.00005
    source: "trim ballasting: 0.9 mm of x_G moves trim pitch 7.5 deg (notes), so 2 mm (17 deg) is more than any trimmed vehicle shows"
  volume_per_depth:
    prior_sd: 5.0e-6
    bounds: [-4.0e-5, 4.0e-5]
    step: 2.0e-7
    source: "hull compressibility (a sea-water-matched hull, 6e-7 m3/m at 0.144 m3) plus, as an apparent value, stratification: a pycnocline of 0.05 kg/m3 per metre acts as 7e-6 m3/m, so sd 5e-6"
  movable_mass:
    prior_sd: 8.0
    bounds: [5.0, 60.0]
    step: 0.2
    source: "App. B: 26 kg of battery on the moving tray; other battery sections carry more or fewer cells, so tens of percent (sd 8 kg)"
  drop_weight_mass:
    prior_sd: 1.0
    bounds: [0.0, 5.0]
    step: 0.05
    source: "App. B: one 1 kg drop weight; it may be absent (dropped, or another configuration)"
  buoyancy_engine_x:
    prior_sd: 0.5
    bounds: [-1.2, 1.2]
    step: 0.01
    source: "App. A does not place the buoyancy engine; on a 2.3 m hull it may sit in any of the central sections (osrf/lrauv's Gazebo Tethys has put it 0.4 and 0.137 m aft), so 0.5 m. Only a log that moves the engine determines it"
  rho:
    prior_sd: 3.0
    bounds: [995.0, 1035.0]
    step: 0.2
    source: "sea water 1020-1030 kg/m3 over the ocean's range of temperature and salinity; fresh water 1000"

# Per-log effects fitted beside the shared structure (every catalogue extension, neutral-centred). Their
# spread is the size a per-mission effect typically has: it decides, by MAP, how a change that one log
# cannot place is shared between a vehicle constant and a mission effect (see the equivalence classes).
effect_prior_sd:          # in each extension's unit (pipeline/vehicle/extensions.py)
  elevator_offset: 2.0    # deg: the reference found -0.9 and -4.8 deg (Table 3.1, notes)
  elevator_backlash: 2.0  # deg: the reference's dead band, 0.65-1 deg (Table 3.1)
  elevator_lag: 1.0       # s
  buoyancy_offset: 0.7    # kg
  cg_x_offset: 0.003      # m: 3 mm is a large trim error (notes: 0.9 mm moves trim pitch 7.5 deg)
  pitch_damping_scale: 0.5
  lift_slope_scale: 0.5

fit:                        # the joint MAP fit (pipeline/diagnose/structure.py)
  max_windows_per_log: 40   # fitted windows per log in the structural fit, evenly spread (40 min of 60 s
                            # windows; the catalogue afterwards fits on all of them)
  max_windows_per_vehicle: 240  # and of all the logs fitted together, shared evenly (twelve 1 h logs: 20 each, 4 h of
                            # flight for a dozen shared coefficients): the joint fit's cost grows with its windows,
                            # what it learns of the shared structure much less. The second-plant test archive
                            # (tests/classify, 12 missions), with this and runner's `refining` together: evaluated
                            # in 408 s CPU against 800 s with 40 a log, M_uw -23.6 against -25.4 (the plant's: 0),
                            # LOMO AUC simulated 0.969 / combined 0.961 against 0.966 / 0.956
  max_logs_per_vehicle: 12  # an archive's logs of one vehicle that identify its structure, evenly spread in time
  max_nfev: 40              # evaluations of the joint fit (least_squares max_nfev), per start
  max_restarts: 4           # the fit starts again from where it stopped; a restart is kept where it lowers the
  restart_gain: 0.1         # cost by more than this fraction. From a model 20 deg off, least_squares stops on ftol
                            # with the trust region collapsed (a second-plant mission with every disturbance: cost
                            # 1.5e7 after 17 evaluations, then 9.8e4 and 4.7e4 from restarts at the same point);
                            # near the minimum a restart wanders along what the data do not determine (the Gazebo
                            # CSVs: 6155 -> 5904 -> 5778, held-out pitch 0.24 -> 0.49 deg), so small gains are refused
  split_windows: [3]        # a further start from a fit on every window cut in three (20 s multiple-shooting
                            # segments): from the file's model the full windows' cost has local minima (second-plant
                            # missions: 3.4e5 direct against 8.8e4 from this start, 1.6e7 against 3.5e4)
  prior_draws: 4            # from one log, further starts: structure drawn within prior_draw_spread prior s.d. of
  prior_draw_spread: 1.5    # the file's values (Sobol), each fitted on the split windows (see refined_starts). With the
                            # CTD's density (2 h second-plant missions, every disturbance): from the file's values and
                            # the split start 4.2e5 and 4.3e5 (held out 0.67 deg, M_uw near its bound), from 3 of 4
                            # draws 2.88e4 (0.25 deg); another mission 4.1e4 direct, 3.0e4 from 2 of 4 draws, the first
                            # of them in both. Each draw costs about a fifth of a 6 h diagnosis (bench identify:
                            # 26 s CPU without draws, 64 s with 4)
  refined_starts: 2         # of the split-window fits (the split start and the draws), the ones this low in MAP cost
                            # on the full windows are fitted on them; the others stop at their split fit. 4 draws, 2
                            # refined, against 2 draws both refined (bench seeds, twenty 2 h missions): the one left at
                            # a poor minimum (M_uw -86, M_qq -44, Z_ww -2307) held out 1.86 -> 1.64x the floor and no
                            # longer named an elevator offset of 0.15 deg, one other 1.70 -> 1.67x, the rest unchanged;
                            # bench identify 39.7 s CPU (34.1 s with 2 draws both refined, 63.9 s with 4 all refined)
  stalled_starts_max_logs: 2 # the starts with the fins stalled among the windows (one through the split windows, and
                            # each refined fit and the best fit again: three or four more joint fits; at 9b0db02,
                            # with the best fit alone stalled again, three) run where at most this many logs are fitted
                            # together, as the drawn starts run from one: from seed 2031's two sweep references
                            # (bench seeds --references 2 --buoyancy-sweep) they found the plant's stall and took
                            # the missions within 1.5x of the floor from 19 to 20 of 20; on the second-plant test
                            # archive (tests/classify, 12 one-hour logs) they took its fixture from 366 s to 663 s
                            # (each beside another test run) and the fresh-clone CI past 20 min
  window_cost_cap: 9.0      # a window costing more than this many times the median window at the fit is weighted down
                            # to it, and the fit continued: one window of a regime the model cannot fly otherwise
                            # decides the structure. Seed 2043's first reference (bench seeds --references 2
                            # --buoyancy-sweep): one 60 s yo-yo reversal at 0.6 m/s, 300 cc heavy, the elevator at its
                            # 15 deg limit where the plant's fins stall, held 97 % of that log's cost (841,000 of
                            # 871,000, median window 550); the two references held out 2.08 and 2.40x their floor
                            # (1.45 and 1.25x capped) and the twenty missions named 9, 9 and 1 of 20 within 1.5x
                            # (10, 10 and 19 capped). Three times the median window's RMS, so a window of ordinary
                            # flight is never touched (seed 2035's references: none)
  xtol: 1.0e-8              # its step tolerance relative to |x|: coefficients of order 1e3 (Z_ww) sit beside
                            # x_G of order 1e-3 m, so the catalogue's coarser fit.xtol would stop x_G early

identifiability:
  determined_ratio: 2.0     # a scaled direction is determined by the data when its singular value exceeds
                            # this many times the prior's (1): the data's information is 4x the prior's
  equivalence_correlation: 0.9  # parameters whose posterior correlation exceeds this form one class; a per-log
                            # effect whose multiple correlation with the structure exceeds it is explained by the structure
  explained_effect_members: 3   # reported with the structural coefficients most correlated with it: on second-plant
                            # missions an elevator lag's multiple correlation 0.91-0.96 came from M_qdot, Z_uq and M_uq

separating_data:            # what would separate the members of a class, for the report
  Muw: "steady flight at several angles of attack at one speed (battery trim sweeps with the elevator held)"
  Zuw: "depth rate at several trimmed angles of attack"
  Muq: "pitch-rate steps at two speeds"
  Zuq: "depth-rate response to pitch-rate steps"
  Mqq: "fast pitch reversals (large q|q|) at low speed"
  Mqdot: "elevator steps: the pitch acceleration right after a step"
  Zww: "steep dives at low speed (large w|w|)"
  fin_lift_slope: "elevator steps at several speeds in the linear range"
  fin_x: "elevator steps at several speeds: the fin's heave force and pitch moment in ratio"
  fin_stall_angle: "elevator steps beyond 10 deg"
  fin_lift_kept_past_stall: "slow flight off neutral buoyancy (the fins carrying the weight past their stall), or elevator steps beyond the stall"
  fin_lift_slope_past_stall: "slow flight off neutral buoyancy at several buoyancy settings past the stall"
  x_g_fixed: "several logs of this vehicle at different battery trims given together, or battery-only pitch tests"
  drop_weight_mass: "a log before and after the drop weight is released"
  rho: "the depth rate with the buoyancy engine at neutral, or a CTD density"
  buoyancy_engine_x: "a buoyancy-engine sweep at cruise: each setting held for minutes, the pitch it trims to"
  elevator_offset: "speed variation, and several logs given together (a constant is shared, a per-log offset is not)"
  cg_x_offset: "several logs of this vehicle given together (shared x_G, per-log offsets)"
  pitch_damping_scale: "several logs of this vehicle given together (shared M_qq, per-log scale)"
  lift_slope_scale: "several logs of this vehicle given together (shared lift slope, per-log scale)"
  buoyancy_offset: "several logs given together, or the depth rate at neutral buoyancy"
  elevator_backlash: "elevator reversals at different rates"
  elevator_lag: "elevator reversals at different rates"

adequacy:                   # the verdict on a calibrated model (pipeline/diagnose/adequacy.py)
  # Calibrated on 8 synthesised 3 h missions of the first plant (the fitted model's own equations, so the
  # model is correct): seeds 777000-777007 of configs/synth.yaml, half with one catalogue effect hidden
  # (drawn as in tests/diagnose/hidden.py), diagnosed with the default tethys.yaml. There, held-out
  # Ljung-Box Q per lag was 73.5-86.8 (p < 1e-150 on every one: open-loop output-error residuals are never
  # white) and CV / in-sample 1.000-1.0030. On the Gazebo testYoYoCircle CSVs with the same model: Q per lag
  # 109, an extension at its bound. Those thresholds sit above the correct-model range by about three of its s.d.
  ljung_box_lags: 10        # lags (4 s at 0.4 s) of each held-out window's pitch residual
  max_ljung_box_q_per_lag: 100.0
  # Held-out pitch RMSE against the floor with the logged speed's noise (floor_with_speed, below), what a correct
  # model leaves: 1.08-1.32x on those missions where the catalogue holds the effect exactly (4.5-7.8x the pitch
  # noise alone), 0.85-1.13x on open-loop yo-yos; 1.99x with a hidden 1.90 deg backlash and 1.52x with 2.17 deg
  # (seed 20261214, 4 h; the catalogue's play operator is named right but fits that plant's backlash only so far).
  # Sending such a log to structural identification misnames the backlash, so the threshold is twice the
  # largest of these, 4x. (It was 20x the pitch noise alone, 1.3 deg on these missions; 4x the floor is 1.0-1.7 deg
  # there, and on a log whose speed is exact, such as the Gazebo CSVs, 4x the pitch noise: 0.2 deg, not 1 deg.)
  max_rmse_to_floor_with_speed: 4.0
  max_cv_to_in_sample: 1.05
  # Screen before forward selection: every extension fitted at once on the structural fit's windows. Only
  # when its held-out RMSE exceeds this many times the pitch noise floor (and the evidence fails the checks above)
  # is the file's model taken as decisively inadequate without the (slow) forward selection on it; every other
  # log is diagnosed as on its own. On the pitch noise alone, so the screen passes most logs before the floor
  # with the speed's noise is computed: 50x is 2-3x the RMSE threshold above on those first-plant missions
  # (4x a floor of 4-6x the pitch noise); the Gazebo CSVs are at ~590x, a 6 h second-plant mission ~170x even
  # after forward selection.
  decisive_rmse_to_noise: 50.0
  # The screen's fit starts from neutral only: it decides nothing finer than 50x, and a local minimum could only
  # raise its RMSE. With 3 starts it was a fifth of a 6 h mission's diagnosis; on the shipped Gazebo CSVs and
  # 6 h second-plant missions one start gives the same decision (far above 50x).
  screen_starts: 1
  # The held-out pitch floor with the logged speed's noise (pipeline/diagnose/adequacy.py, floor_with_speed):
  # realisations of that noise propagated through the forced speed. 16 draws: the floor's own Monte Carlo
  # spread is about 1/sqrt(2 x 16) = 18 % in variance, 9 % in RMSE.
  speed_floor_draws: 16
  # A held-out window flies beyond the envelope a vehicle file's structure was identified over
  # (pipeline/diagnose/envelope.py) when its mean speed is more than this outside the identified range or the
  # 95th percentile of its |fin angle of attack| more than this above the identified largest: half a speed-command
  # step (configs/synth.yaml plan.speed_quantum 0.1 m/s) and one degree, about the s.d. of that percentile between
  # windows flown at one speed (0.3-1.2 deg over the speed levels of 2 h second-plant missions).
  envelope_speed_margin_m_s: 0.05
  envelope_angle_margin_deg: 1.0
