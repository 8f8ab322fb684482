# Tethys-class LRAUV: the project's baseline vehicle model.
#
# Every entry: value, unit (SI), source. "App. A" is Appendix A (vehicle_coeffs.m) of the reference,
# "App. B" the run globals of its simulator (LRAUV_SIM.m), both of B. Y. Raanan, "Fault detection for
# long-duration AUV missions with minimal human intervention", MBARI internship report, 2014. Axes are SNAME body axes (x forward, y starboard,
# z down), origin at the centre of buoyancy. Where the run settings scale an Appendix A value, the baseline
# here is the scaled value the reference actually flew with, and `appendix_a` keeps the unscaled one.
name: tethys
description: Tethys-class LRAUV, coefficients of Appendix A with the run settings of Appendix B

coefficients:
  # --- environment ---------------------------------------------------------------------------------
  rho:      {value: 1025.0,        unit: kg/m3, source: "App. A: sea water density"}
  g:        {value: 9.80665,       unit: m/s2,  source: "App. A: gravity"}

  # --- mass properties ------------------------------------------------------------------------------
  mass:     {value: 147.8671,      unit: kg,    source: "App. A: flooded vehicle mass"}
  volume:   {value: 0.144260585365854, unit: m3, source: "App. A: displaced volume, 1450 N buoyancy in 1025 kg/m3, bladder at default"}
  volume_per_depth: {value: 0.0,    unit: m3/m,  source: "App. A: none (the reference models a rigid hull in water of one density)"}
  x_g_fixed: {value: 0.0,          unit: m,     source: "App. A: xg of the vehicle less the movable battery and drop weight"}
  y_g:      {value: 0.0,           unit: m,     source: "App. A: yg (commented alternative -0.000236)"}
  z_g:      {value: 0.006794,      unit: m,     source: "App. A / App. B: zg = 0.0067940"}
  x_b:      {value: 0.0,           unit: m,     source: "App. A: xb (commented alternative 0.1181)"}
  y_b:      {value: 0.0,           unit: m,     source: "App. A: yb"}
  z_b:      {value: 0.0,           unit: m,     source: "App. A: zb"}
  buoyancy_engine_x: {value: 0.0,  unit: m,     source: "App. A does not place the buoyancy engine: at the centre of buoyancy, as Eq. 2.3 takes all buoyancy (structural identification fits it from a log that moves the engine)"}
  Ixx:      {value: 3.0,           unit: kg*m2, source: "App. A: diagonal inertia tensor"}
  Iyy:      {value: 41.980233,     unit: kg*m2, source: "App. A: diagonal inertia tensor"}
  Izz:      {value: 41.980233,     unit: kg*m2, source: "App. A: diagonal inertia tensor"}
  movable_mass:   {value: 26.0,    unit: kg,    source: "App. B: movableMass, battery on the moving tray"}
  drop_weight_mass: {value: 1.0,   unit: kg,    source: "App. B: dropWtMass, drop weight #1"}
  drop_weight_x:  {value: -0.133,  unit: m,     source: "App. B: dropWtX, x of drop weight #1"}

  # --- added mass (App. A prints some of these names with typos: 'Zvdot' is Zwdot, 'Xvdot' is Xudot) --
  Xudot:    {value: -4.876161,     unit: kg,    source: "App. A ('Xvdot')"}
  Yvdot:    {value: -126.324739,   unit: kg,    source: "App. A"}
  Zwdot:    {value: -126.324739,   unit: kg,    source: "App. A ('Zvdot')"}
  Kpdot:    {value: 0.0,           unit: kg*m2, source: "App. A ('Kpddot')"}
  Mqdot:    {value: -33.463086,    unit: kg*m2, source: "App. A"}
  Nrdot:    {value: -33.463086,    unit: kg*m2, source: "App. A ('Nrddot')"}
  Yrdot:    {value: -7.117842,     unit: kg*m,  source: "App. A ('Yrddot')"}
  Nvdot:    {value: -7.117842,     unit: kg*m,  source: "App. A"}
  Zqdot:    {value: 7.117842,      unit: kg*m,  source: "App. A ('Zqddot')"}
  Mwdot:    {value: 7.117842,      unit: kg*m,  source: "App. A ('Mwddot')"}

  # --- axial and cross-flow drag, lift, added-mass cross terms ---------------------------------------
  Xuu:      {value: -6.9835,       unit: kg/m,  source: "LRAUV_Xprop.m of the reference's code: -0.5 rho Cd (A_front + A_elev Cd0), Cd 0.185, hull diameter 0.3048 m"}
  Xvv:      {value: -54.370919,    unit: kg/m,  source: "App. A"}
  Xww:      {value: -54.370919,    unit: kg/m,  source: "App. A"}
  Xqq:      {value: 7.117842,      unit: kg*m,  source: "App. A"}
  Xrr:      {value: 7.117842,      unit: kg*m,  source: "App. A"}
  Xwq:      {value: -126.324739,   unit: kg,    source: "App. A"}
  Xvr:      {value: 126.324739,    unit: kg,    source: "App. A"}
  Yvv:      {value: -601.274653,   unit: kg/m,  source: "App. A: cross-flow drag Yv|v|"}
  Yrr:      {value: 0.0,           unit: kg*m,  source: "App. A: cross-flow drag Yr|r|"}
  Yuv:      {value: -23.954759,    unit: kg/m,  source: "App. A: body lift force and fin lift"}
  Yur:      {value: 8.719853,      unit: kg,    source: "App. A: added-mass cross term and fin lift"}
  Ywp:      {value: 126.324739,    unit: kg,    source: "App. A: added-mass cross term"}
  Ypq:      {value: -7.117842,     unit: kg*m,  source: "App. A: added-mass cross term (-Zqdot)"}
  Zww:      {value: -601.274653,   unit: kg/m,  source: "App. A: cross-flow drag Zw|w|"}
  Zqq:      {value: 0.0,           unit: kg*m,  source: "App. A: cross-flow drag Zq|q|"}
  Zuw:      {value: -23.954759,    unit: kg/m,  source: "App. A: body lift force and fin lift"}
  Zuq:      {value: -8.719853,     unit: kg,    source: "App. A: added-mass cross term and fin lift"}
  Zvp:      {value: -126.324739,   unit: kg,    source: "App. A: added-mass cross term"}
  Zrp:      {value: -7.117842,     unit: kg*m,  source: "App. A: added-mass cross term (Yrdot)"}
  Kpp:      {value: -0.191601,     unit: kg*m2, source: "App. A: rolling resistance Kp|p|"}
  Mww:      {value: -58.113144,    unit: kg,    source: "App. A: cross-flow drag (-Nv|v|)"}
  Mqq:      {value: -221.44463495, unit: kg*m2, source: "App. B: 0.35 x App. A Mqq (-632.698957); Table 3.1", appendix_a: -632.698957}
  Muw:      {value: 105.660262,    unit: kg,    source: "App. A: body and fin lift and Munk moment (printed 'Muv'; Eq. 2.5 and the code use Muw)"}
  Muq:      {value: -61.182063,    unit: kg*m,  source: "App. A: added-mass cross term and fin lift"}
  Mvp:      {value: 7.117842,      unit: kg*m,  source: "App. A: added-mass cross term (-Yrdot)"}
  Mrp:      {value: 33.463086,     unit: kg*m2, source: "App. A: added-mass cross term (the code's Mpr)"}
  Nvv:      {value: 58.113144,     unit: kg,    source: "App. A: cross-flow drag Nv|v|"}
  Nrr:      {value: -632.698957,   unit: kg*m2, source: "App. A: cross-flow drag Nr|r|"}
  Nuv:      {value: -105.660262,   unit: kg,    source: "App. A: body and fin lift and Munk moment"}
  Nur:      {value: -61.182063,    unit: kg*m,  source: "App. A: added-mass cross term and fin lift"}
  Nwp:      {value: 7.117842,      unit: kg*m,  source: "App. A: added-mass cross term (Zqdot)"}
  Npq:      {value: -33.463086,    unit: kg*m2, source: "App. A: added-mass cross term"}

  # --- fins (MBARI's fin model, robsFins.m of the reference's code) --------------------------------
  fin_area:          {value: 0.0115,  unit: m2,  source: "App. A / App. B: Sfin, area of one fin"}
  fin_x:             {value: -0.633,  unit: m,   source: "App. A / App. B: xfin, midpoint to elevator axle"}
  fin_offset:        {value: 0.152,   unit: m,   source: "App. A / App. B: zfin, centreline to fin (span offset of every fin)"}
  fin_lift_slope:    {value: 6.195,   unit: 1/rad, source: "App. B: dCL = 1.5 x 4.13; Table 3.1", appendix_a: 4.13}
  fin_aspect_ratio:  {value: 6.5,     unit: "-", source: "App. B: ARE"}
  fin_crossflow_drag: {value: 0.03,   unit: "-", source: "App. B: CDC, cross-flow drag coefficient (quadratic lift term CDC/ARE)"}
  fin_min_drag:      {value: 0.03,    unit: "-", source: "robsFins.m: Cd0, minimum reaction drag"}
  fin_oswald_efficiency: {value: 0.9, unit: "-", source: "robsFins.m: ec, span efficiency of the induced drag"}
  fin_stall_angle:   {value: 0.5235987755982988, unit: rad, source: "robsFins.m: 30 deg, no lift beyond"}
  fin_lift_kept_past_stall: {value: 0.0, unit: "-", source: "robsFins.m: no lift beyond the stall (the fraction of the stall's lift coefficient kept past it)"}
  fin_lift_slope_past_stall: {value: 0.0, unit: 1/rad, source: "robsFins.m: no lift beyond the stall (the lift coefficient's slope past it)"}
  fin_speed_cutoff:  {value: 0.001,   unit: m/s, source: "robsFins.m: no fin force below this local flow speed"}

  # --- propulsion ------------------------------------------------------------------------------------
  propeller_torque:  {value: 0.23,    unit: N*m, source: "App. A: Kprop, propeller torque at cruise"}
  speed_per_prop_rate: {value: 0.03184713375796178, unit: m/s per rad/s, source: "project assumption: 1/31.4, Tethys near 1.0 m/s at 31.4 rad/s (about 300 rpm); no propeller map published in the reference"}

  # --- actuators: servo rates and travels. The reference gives none (its simulator takes the logged fin
  # angles and battery position as they are); these are this project's plausible Tethys-class values,
  # the ones its mission synthesiser has flown with from the start, not measured on an MBARI vehicle.
  elevator_rate:      {value: 0.17453292519943295, unit: rad/s, source: "project choice: 10 deg/s elevator servo slew rate"}
  elevator_limit:     {value: 0.2617993877991494,  unit: rad,   source: "project choice: +-15 deg elevator servo travel (inside the 30 deg fin stall angle)"}
  elevator_delay:     {value: 0.0,    unit: s,     source: "the reference's simulator takes the logged fin angle as the acting one (no latency)"}
  rudder_rate:        {value: 0.17453292519943295, unit: rad/s, source: "project choice: 10 deg/s rudder servo slew rate, as the elevator"}
  rudder_limit:       {value: 0.2617993877991494,  unit: rad,   source: "project choice: +-15 deg rudder servo travel, as the elevator"}
  mass_position_min:  {value: -0.015, unit: m,   source: "project choice: battery travel aft of the centre of buoyancy"}
  mass_position_max:  {value: 0.025,  unit: m,   source: "project choice: battery travel forward of the centre of buoyancy"}
  mass_position_rate: {value: 0.001,  unit: m/s, source: "project choice: mass shifter slew rate"}

  # --- sensors ---------------------------------------------------------------------------------------
  pitch_sensor_bias:  {value: 0.0,    unit: rad, source: "project choice: the attitude sensor taken as aligned with the hull; the reference states no mounting bias"}
  ballast_density:    {value: 1025.0, unit: kg/m3, source: "project choice: the density rho refers to (App. A: sea water density); with a CTD the water's departure from it moves the buoyancy"}
