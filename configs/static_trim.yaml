# Settings of the static-trim analysis (pipeline/diagnose/static_trim.py): logs that window selection refuses
# (propeller off, at the surface) are classified by what moved, and the quasi-static balances they allow are
# fitted. Units SI unless a key names another.

classify:
  propeller_off_rad_s: 1.0        # |propeller rate| below this on every sample: no thrust, no fin lift, so the
                                  # vehicle is held by weight, buoyancy and heave drag only (cruise is ~31 rad/s)
  battery_travel_m: 0.005         # battery range beyond this: a battery trim test. 5 mm moves x_G by ~1 mm, about
                                  # 8 deg of pitch on a Tethys (tan(theta) = m_batt dx / (m z_G)); the 1 mm of
                                  # jitter at a log's end moves it by ~1.5 deg and is not a test
  buoyancy_travel_m3: 2.0e-5      # buoyancy-engine range beyond this (20 cc, 0.2 N of net weight, a terminal heave
                                  # speed of ~0.02 m/s through Z_ww = -601 kg/m): a buoyancy-engine test
  surface_depth_m: 2.0            # deepest sample shallower than this: the test was flown at the surface (the
                                  # same limit as calibration's windows.min_depth_m)

quasi_static:
  smoothing_s: 10.0               # centred moving average of depth rate before it is differentiated and squared
                                  # (quantised at 0.4 s; ~half the pitch period of 16 s)
  max_pitch_rate_deg_s: 1.5       # a sample enters the pitch balances only while |q| (smoothed) is below this.
                                  # Battery ramps at 0.7 mm/s (the Gazebo joint's limit) pitch at ~1.1 deg/s:
                                  # M_qq q|q| = 632.7 x 0.019^2 = 0.23 N m, 3.5 % of the restoring moment at
                                  # 40 deg (z_G W sin 40 = 6.5 N m); I_yy q-dot is ~0 at a steady ramp. The fast
                                  # returns (~4 deg/s) and the first transient are left out
  min_samples: 50                 # fewer quasi-static samples than this and the balance is not fitted
  hac_max_lag_s: 120.0            # Newey-West lag window of the regression errors: longer than the pitch period
                                  # (~16 s) and the buoyancy engine's step cycle (~10 s), so the intervals count
                                  # plateaus, not samples

uncertainty:
  z_g_relative_sd: 0.025          # z_G is not identified by a static test apart from m_batt/m (only their ratio
                                  # is): App. A gives 6.794 mm; osrf/lrauv's tethys model.sdf (commit 00128b9)
                                  # centres its buoyancy box 7 mm above the origin, where every mass sits
                                  # (z_G ~ 6.96 mm, 2.4 % apart). This s.d. enters every estimate scaled by z_G.
  heave_smoothing_bias_fraction: 1.5e-4  # model-form s.d. of Z_ww as a fraction of it. w is smoothed over
                                  # smoothing_s before w|w| is formed, and smooth(w)^2 < smooth(w^2) through
                                  # the heave transients: on the test's quasi-static plant with its noise
                                  # switched off (draws 1..22), Z_ww comes out 0.049..0.068 kg/m (0.8..1.2e-4
                                  # of it) too small, always with the same sign. The neutral volume is off by
                                  # only 0.0004..0.0007 cc (0.5 % of its interval), so it gets no allowance.
                                  # Forming w|w| from less-smoothed w (0, 0.8 or 2 s) and smoothing the
                                  # product removes this bias on the plant but breaks the Gazebo runs (neutral
                                  # volume 461..491 cc, Z_ww -153..-546 kg/m with none): their depth rate
                                  # carries the pitch oscillation (0.013 m/s r.m.s. above 10 s), and its
                                  # square is not heave drag. The seed-7 miss is noise, not this bias: see
                                  # fixed_b_critical_95, whose fixed-b critical value every HAC interval now
                                  # uses.

public:                           # osrf/lrauv's Gazebo Tethys: what the logs are compared with
  battery_mass:          {value: 31.7307, unit: kg,  source: "osrf/lrauv lrauv_description/models/tethys/model.sdf.in: battery link mass"}
  neutral_volume:        {value: 5.0e-4,  unit: m3,  source: "osrf/lrauv tethys_equipped/model.sdf: BuoyancyEnginePlugin neutral_volume 500 cc"}
  Zww:                   {value: -601.27, unit: kg/m, source: "osrf/lrauv tethys_equipped/model.sdf: HydrodynamicsPlugin zWW"}
  buoyancy_engine_x:     {value: -0.137,  unit: m,   source: "osrf/lrauv model.sdf.in: buoyancy_engine link at 0.137 m along the model's x, which points aft (the model faces -X)"}
  buoyancy_engine_x_older: {value: -0.4,  unit: m,   source: "osrf/lrauv model.sdf at commit 00128b9: buoyancy_engine link at 0.4 m aft"}
