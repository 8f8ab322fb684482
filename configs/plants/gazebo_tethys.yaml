# The second plant (pipeline/synth/second_plant.py): a Gazebo-like Tethys, written apart from the fitted model.
#
# Calibration and diagnosis never read this folder; `configs/vehicles/` holds the fitted model's files.
# Every entry: value, unit, source. Units are SI; a unit `deg` is converted to radians on loading.
# Sources name the files of the public repository osrf/lrauv (Apache-2.0) that state the value:
#   model.sdf    = lrauv_description/models/tethys_equipped/model.sdf (plugins: hydrodynamics, LiftDrag, thruster)
#   model.sdf.in = lrauv_description/models/tethys/model.sdf.in      (links, masses, inertias, joints)
#   Hydro        = lrauv_gazebo_plugins/src/HydrodynamicsPlugin.cc
# That model faces −X: its +x is aft, so a position
# x_sdf there is x = −x_sdf in the SNAME body axes used here (x forward, y starboard, z down, origin at the
# centre of buoyancy of the hull). "Ours" marks a value osrf/lrauv does not state, with the reason for it.
name: gazebo_tethys
vehicle: tethys         # the vehicle name the logs carry (archive path and `vehicle` attribute)
description: Gazebo-like Tethys hull (diagonal added mass, quadratic damping, no added-mass Coriolis), LiftDrag fins, thruster law

coefficients:
  # --- environment ---------------------------------------------------------------------------------------
  g:                  {value: 9.80665,     unit: m/s2,  source: "standard gravity"}
  density_top:        {value: 1024.25,     unit: kg/m3, source: "ours: surface-layer sea water above a summer pycnocline (Monterey Bay, sigma-t about 24.3)"}
  density_bottom:     {value: 1025.75,     unit: kg/m3, source: "ours: below the pycnocline (sigma-t about 25.8); model.sdf's plugins use one density, 1025"}
  pycnocline_depth:   {value: 40.0,        unit: m,     source: "ours: centre of the tanh density step, inside the yo-yo envelope"}
  pycnocline_thickness: {value: 10.0,      unit: m,     source: "ours: half-width of the tanh density step"}
  salinity:           {value: 33.6,        unit: "1e-3", source: "ours: practical salinity of Monterey Bay's upper 100 m (33.4-33.9, PSS-78), held through the column: its pycnocline is a thermocline, the temperature the CTD logs giving the density above by TEOS-10"}

  # --- mass properties (model.sdf.in links; the small fin, propeller and engine links carry '@neutral_buoyancy' collisions, so their weight and buoyancy cancel and they are left out) --
  hull_mass:          {value: 114.8364,    unit: kg,    source: "model.sdf.in base_link: '146.5671 subtracted by battery mass' (146.5671 - 31.7307)"}
  hull_x_g:           {value: -0.15556,    unit: m,     source: "model.sdf.in base_link pose '@calculated' 'to offset battery CoM': -31.7307 * 0.563 / 114.8364, so that the vehicle's centre of gravity is at the origin with the battery joint at 0"}
  z_g:                {value: 0.006794,    unit: m,     source: "ours: osrf/lrauv states no z of the centre of gravity (base_link pose '@calculated'); the reference's App. A zg, for roll and pitch stiffness"}
  hull_inertia_xx:    {value: 3.0,         unit: kg*m2, source: "model.sdf.in base_link ixx"}
  hull_inertia_yy:    {value: 41.980233,   unit: kg*m2, source: "model.sdf.in base_link iyy (about the link's centre of mass)"}
  hull_inertia_zz:    {value: 41.980233,   unit: kg*m2, source: "model.sdf.in base_link izz"}
  battery_mass:       {value: 31.7307,     unit: kg,    source: "model.sdf.in battery link mass"}
  battery_x:          {value: 0.563,       unit: m,     source: "model.sdf.in battery inertial pose -0.563 (model faces -X: 0.563 m forward) at joint position 0"}
  battery_inertia_xx: {value: 0.2327,      unit: kg*m2, source: "model.sdf.in battery ixx"}
  battery_inertia_yy: {value: 1.0930,      unit: kg*m2, source: "model.sdf.in battery iyy"}
  battery_inertia_zz: {value: 1.0344,      unit: kg*m2, source: "model.sdf.in battery izz"}

  # --- hydrostatics ----------------------------------------------------------------------------------------
  hull_volume:        {value: 0.1424922927, unit: m3,    source: "ours: neutral at 1025 kg/m3 (model.sdf's fluid density) with the engine at its neutral volume: 146.5671 / 1025 - 0.0005"}
  engine_x:           {value: -0.137,      unit: m,     source: "model.sdf.in buoyancy_engine link pose 0.137 (aft)"}
  engine_neutral_volume: {value: 0.0005,   unit: m3,    source: "model.sdf BuoyancyEnginePlugin neutral_volume (500 cc); the engine is held there, as the yo-yo logs say, unless the plan sweeps it"}
  engine_rate:        {value: 3.0e-6,      unit: m3/s,  source: "the LRAUV application's testDepthVBS runs on this Gazebo model (tests/data/lrauv-app-csv): 500 -> 291 cc at about 3 cc/s"}

  # --- hull hydrodynamics (model.sdf HydrodynamicsPlugin; Hydro applies -M_A nu_dot and D(nu) nu, enable_coriolis false) --
  added_mass_x:       {value: -4.876161,   unit: kg,    source: "model.sdf xDotU"}
  added_mass_y:       {value: -126.324739, unit: kg,    source: "model.sdf yDotV"}
  added_mass_z:       {value: -126.324739, unit: kg,    source: "model.sdf zDotW"}
  added_mass_roll:    {value: 0.0,         unit: kg*m2, source: "model.sdf kDotP"}
  added_mass_pitch:   {value: -33.46,      unit: kg*m2, source: "model.sdf mDotQ"}
  added_mass_yaw:     {value: -33.46,      unit: kg*m2, source: "model.sdf nDotR"}
  damping_x:          {value: -6.2282,     unit: kg/m,  source: "model.sdf xUU (linear xU 0)"}
  damping_y:          {value: -601.27,     unit: kg/m,  source: "model.sdf yVV (linear yV 0)"}
  damping_z:          {value: -601.27,     unit: kg/m,  source: "model.sdf zWW (linear zW 0)"}
  damping_roll:       {value: -0.1916,     unit: kg*m2, source: "model.sdf kPP (linear kP 0)"}
  damping_pitch:      {value: -632.698957, unit: kg*m2, source: "model.sdf mQQ (linear mQ 0), App. A's unscaled Mqq"}
  damping_yaw:        {value: -632.698957, unit: kg*m2, source: "model.sdf nRR (linear nR 0)"}

  # --- fins: one gz-sim LiftDrag surface per pair (model.sdf 'Horizontal fin', 'Vertical fin') ----------------
  fin_lift_slope:     {value: 4.13,        unit: 1/rad, source: "model.sdf LiftDrag cla"}
  fin_lift_slope_stall: {value: -1.1,      unit: 1/rad, source: "model.sdf LiftDrag cla_stall (lift slope past stall)"}
  fin_drag_slope:     {value: 0.2,         unit: 1/rad, source: "model.sdf LiftDrag cda"}
  fin_drag_slope_stall: {value: 0.03,      unit: 1/rad, source: "model.sdf LiftDrag cda_stall"}
  fin_stall_angle:    {value: 0.17,        unit: rad,   source: "model.sdf LiftDrag alpha_stall (9.7 deg)"}
  fin_area:           {value: 0.0244,      unit: m2,    source: "model.sdf LiftDrag area, per fin pair"}
  fin_x:              {value: -1.05,       unit: m,     source: "model.sdf.in horizontal_fins and vertical_fins link pose 1.05 (aft); LiftDrag cp 0 0 0 at the link"}
  fin_speed_cutoff:   {value: 0.01,        unit: m/s,   source: "gz-sim LiftDrag: no force at a surface speed of 0.01 m/s or less"}

  # --- propulsion (model.sdf gz::sim::systems::Thruster, velocity control: the propeller turns at its command) --
  thrust_coefficient: {value: 0.004312328, unit: "-",   source: "model.sdf Thruster thrust_coefficient; thrust = C_t rho D^4 omega|omega|"}
  propeller_diameter: {value: 0.2,         unit: m,     source: "model.sdf Thruster propeller_diameter"}

  # --- actuators: the plant's own servo and battery drive -----------------------------------------------
  elevator_limit:     {value: 15.0,        unit: deg,   source: "model.sdf.in horizontal_fins_joint limits +-0.261799 rad"}
  elevator_rate:      {value: 10.0,        unit: deg/s, source: "ours: osrf/lrauv's JointPositionController (p_gain 0.1) states no rate"}
  elevator_time_constant: {value: 0.3,     unit: s,     source: "ours: first-order approach of the fin to its command below the rate limit"}
  elevator_encoder_quantum: {value: 0.02,  unit: deg,   source: "ours: resolution of the reported fin angle"}
  battery_min:        {value: -0.03,       unit: m,     source: "model.sdf.in battery_joint limit lower"}
  battery_max:        {value: 0.03,        unit: m,     source: "model.sdf.in battery_joint limit upper"}
  battery_speed:      {value: 0.0007,      unit: m/s,   source: "model.sdf battery JointPositionController cmd_max 0.0007 (velocity commands); battery_joint velocity 0.0007"}
  battery_gain:       {value: 1.0,         unit: 1/s,   source: "JointPositionController default p_gain (model.sdf sets none for the battery): velocity = gain x position error"}
  battery_deadband:   {value: 0.0005,      unit: m,     source: "ours: the drive rests within this of its command (a real mass shifter does not hunt sensor noise)"}
  rudder_limit:       {value: 15.0,        unit: deg,   source: "ours: as the elevator (the vertical fins are the same part on a second joint)"}
  speed_per_prop_rate: {value: 0.0318471338, unit: m/s per rad/s, source: "ours: the LRAUV application's speed command to propeller rate, 1 m/s at 31.4 rad/s as the CSVs log"}

disturbances:
  # drawn per mission: wave phases, current direction and the sign of the pitch bias (see `draw_water_column`)
  internal_wave_periods:    {value: [540.0, 960.0, 1620.0], unit: s,   source: "ours: internal-wave periods above the local buoyancy period (a few minutes)"}
  internal_wave_amplitudes: {value: [0.02, 0.015, 0.01],    unit: m/s, source: "ours: vertical water velocity amplitudes at the mode's maximum (cm/s)"}
  internal_wave_mode_depth: {value: 150.0,                  unit: m,   source: "ours: first baroclinic mode, w ~ sin(pi z / H), zero at the surface and at H"}
  current_speed_range:      {value: [0.05, 0.25],           unit: m/s, source: "ours: uniform horizontal current, direction drawn"}
  pitch_bias_range:         {value: [0.2, 0.8],             unit: deg, source: "ours: attitude-sensor mounting bias, magnitude drawn, sign drawn"}
