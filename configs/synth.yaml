# Settings of the mission synthesiser (pipeline/synth): controller, sensors, logging, fault and hidden-effect
# ranges. Units: SI unless a key ends in _deg (degrees, degrees/s, degrees per metre: converted to radians on
# loading). Values are this project's choices for a plausible Tethys-class yo-yo, not MBARI's settings.
# The servo rates and travels and the propeller advance belong to the vehicle (configs/vehicles/*.yaml).

flight:
  step_s: 0.1                 # fine integration and control step [s]
  fast_rate_hz: 10.0          # attitude stream (pitch, roll, heading) [Hz]
  slow_rate_hz: 2.5           # everything else (the LRAUV control/log cycle) [Hz]
  initial_mass_position: 0.005   # battery position at the start [m]; about x_G over x_B for Tethys
  pitch_guard_deg: 80.0       # abandon a flight beyond this pitch (Euler angles are singular at 90 deg)

  gains:
    depth_gain_deg: 3.0               # pitch command per metre of depth error [deg/m]
    pitch_limit_deg: 20.0             # dive/climb pitch, as the reference's missions flew [deg]
    flip_margin: 1.5                  # the yo-yo turns this close to the envelope [m]
    pitch_kp: 1.0                     # elevator per pitch error [rad/rad]
    pitch_ki: 0.05                    # [rad/(rad s)]
    pitch_kd: 1.0                     # elevator per pitch rate [rad/(rad/s)]
    pitch_integral_limit: 2.0         # [rad s]
    elevator_quantum_deg: 0.02        # encoder resolution of the servo report [deg]
    trim_gain: 0.0003                 # battery trim rate per low-passed elevator [m/(rad s)]
    trim_filter_time: 300.0           # low-pass of the elevator seen by the trim [s]
    mass_pitch_feedforward: -0.02     # battery per pitch command [m/rad]: forward to dive
    mass_pitch_gain: 0.05             # battery per pitch error [m/rad]: the battery shares pitch control
    mass_deadband: 0.0005             # battery servo dead band [m]
    trim_hold_error: 0.002            # no trimming while the battery is further than this from its command [m]
    heading_kp: 1.0                   # rudder per heading error [rad/rad]
    heading_ki: 0.005                 # [rad/(rad s)]
    heading_kd: 2.0                   # rudder per yaw rate [rad/(rad/s)]
    heading_integral_limit: 2.0       # [rad s]
    speed_time_constant: 10.0         # propeller lag behind the speed command [s]
    descend_mode: 1                   # VerticalControl/verticalMode codes
    ascend_mode: 2

  noise:                              # one standard deviation; quanta are the logged resolution
    pitch_deg: 0.07
    roll_deg: 0.07
    heading_deg: 0.2
    rate_deg: 0.1                     # gyro, used by the controller only [deg/s]
    depth: 0.02                       # [m]
    speed: 0.1                        # speed through water; the reference found it very noisy [m/s]
    angle_quantum_deg: 0.01
    depth_quantum: 0.001              # [m]

  contact:                            # seafloor contact (bottoming)
    nose_x: 1.05                      # contact points on the hull underside [m], body x
    tail_x: -1.05
    hull_radius: 0.15                 # [m]; hull diameter 0.3048 m
    stiffness: 2000.0                 # [N/m]
    damping: 500.0                    # [N s/m]
    friction: 0.3                     # Coulomb coefficient [-]
    friction_speed: 0.05              # friction fades out below this sliding speed [m/s]

plan:
  depth_min_range: [5.0, 10.0]          # top of the yo-yo envelope [m]
  depth_max_range: [40.0, 80.0]         # bottom of the yo-yo envelope [m]
  speed_range: [0.6, 1.4]               # speed commands [m/s]
  speed_quantum: 0.1                    # [m/s]
  speed_interval_range_s: [1200.0, 3600.0]    # time between speed changes: 20-60 min [s]
  heading_interval_range_s: [900.0, 3600.0]   # time between heading changes [s]
  # A commissioning buoyancy sweep (second plant only; draw_flight_plan buoyancy_sweep): each setting, relative to
  # neutral [cc, + = light], for an equal share of the mission. 300 cc is 3 N of net weight, inside the range of
  # the hidden buoyancy offsets (effect_priors, 0.1-0.5 kg), for the fins and the hull to carry as on a heavy or
  # light mission (seed 2035's reference, its fitted windows reached 7.1 deg of fin angle of attack, 95th percentile
  # per window: still short of the plant's 9.7 deg stall). The Gazebo testDepthVBS logs move the engine 209 cc off
  # neutral. With +-120 cc (bench seeds --references 1 --buoyancy-sweep, seed 2027) the two missions hiding
  # 0.25-0.3 kg stayed at 1.52 and 1.58x the floor.
  buoyancy_sweep_cc: [-300.0, -150.0, 0.0, 150.0, 300.0]

logging:
  # rate of every logged variable [Hz]; attitude must divide flight.fast_rate_hz, the rest flight.slow_rate_hz
  rates_hz:
    platform_pitch_angle: 10.0
    platform_roll_angle: 10.0
    platform_orientation: 10.0
    depth: 2.5
    platform_speed_wrt_sea_water: 2.5
    latitude: 0.5
    longitude: 0.5
    ElevatorServo/platform_elevator_angle: 2.5
    RudderServo/platform_rudder_angle: 2.5
    ThrusterServo/platform_propeller_rotation_rate: 2.5
    MassServo/platform_mass_position: 2.5
    BuoyancyServo/platform_buoyancy_position: 0.5
    VerticalControl/pitchCmd: 2.5
    VerticalControl/depthCmd: 2.5
    VerticalControl/elevatorAngleCmd: 2.5
    VerticalControl/massPositionCmd: 2.5
    VerticalControl/verticalMode: 2.5
    SpeedControl/speedCmd: 2.5
  jitter_s: 0.02                  # timestamps are the sample instant plus uniform(-jitter, +jitter) [s]
  bad_timestamps:                 # per time base (variables of one group and rate share their times)
    nan: 1
    zero: 1
    far_future: 1
    back_step: 1
    duplicate: 1
  far_future_offset_s: 1.0e+9     # a far-future stamp is this far ahead (about 32 years) [s]
  back_step_range_s: [1.0, 5.0]   # a back-step stamp is this much before its neighbours [s]
  gaps_per_hour: 0.5              # logger dropouts, all variables at once (rounded up per mission)
  gap_range_s: [10.0, 60.0]
  gap_fault_clearance_s: 30.0     # dropouts keep this far from labelled fault intervals [s]
  origin_deg: [36.80, -121.90]    # latitude, longitude of the start (Monterey Bay) [deg]
  earth_radius: 6371000.0         # spherical Earth for the dead-reckoned position [m]
  buoyancy_neutral_cc: 500.0      # buoyancy engine position logged at neutral (the engine is not used) [cc]

syslog:
  # CRITICAL lines the vehicle writes for some faults, `delay_s` after the fault (bottoming: after the first
  # contact). Kinds not listed here leave no trace in the syslog.
  critical:
    bottoming:
      component: VerticalControl
      text: "Vehicle appears to be stuck on the bottom: depth not increasing with elevator at limit"
      delay_s: 12.0
    elevator_stuck:
      component: ElevatorServo
      text: "Elevator not responding to command: position error exceeds limit"
      delay_s: 20.0
  info_component: MissionManager

hidden_effects:
  # prior of each ModelExtensions effect (units deg, s, kg, m, -): present with `probability`, value uniform in
  # [low, high], with a random sign when `signed`
  elevator_offset:     {probability: 0.5, low: 0.5, high: 2.0, signed: true}
  elevator_backlash:   {probability: 0.3, low: 0.5, high: 2.0, signed: false}
  elevator_lag:        {probability: 0.3, low: 0.3, high: 1.5, signed: false}
  buoyancy_offset:     {probability: 0.4, low: 0.1, high: 0.5, signed: true}
  cg_x_offset:         {probability: 0.4, low: 0.0005, high: 0.002, signed: true}
  pitch_damping_scale: {probability: 0.3, low: 0.5, high: 2.5, signed: false}
  lift_slope_scale:    {probability: 0.3, low: 0.6, high: 1.3, signed: false}

faults:
  edge_margin_s: 900.0          # drawn faults keep this far from the mission's start and end [s]
  spacing_s: 600.0              # and this far from each other [s]
  battery_acting_m: 0.001       # a stuck battery is labelled while its command is this far from it [m]: 1 mm of
                                # 26 kg is 0.26 N m, a pitch change of about 1.5 deg before the elevator takes it
  battery_merge_s: 60.0         # its stretches closer than this are one label [s]
  elevator_loss:  {duration_s: [900.0, 2400.0], value: [0.2, 0.5]}    # lift factor [-]
  # elevator_stuck: the elevator jams within +-value of neutral [deg]; a jam beyond ~4 deg at 1.4 m/s pitches the model
  # past 80 deg. collision: pitch moment magnitude [N m]; beyond this range the vehicle passes 80 deg at 0.6 m/s.
  elevator_stuck: {duration_s: [300.0, 900.0], value_deg: [1.0, 3.0]}
  collision:      {duration_s: [2.0, 4.0], value: [10.0, 25.0]}
  bottoming:      {duration_s: [900.0, 1500.0], value: [5.0, 20.0]}   # seafloor rise above the envelope bottom [m]
  battery_stuck:  {duration_s: [1200.0, 2400.0]}
