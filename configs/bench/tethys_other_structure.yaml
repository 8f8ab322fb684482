# A plant for `python -m pipeline.bench identify`: the baseline Tethys with the structural differences that
# osrf/lrauv's Gazebo model files state (shared/notes/gazebo-tethys.md: tethys_equipped/model.sdf,
# HydrodynamicsPlugin.cc), flown by the existing synthesiser. It stands in for the second plant until that
# lands; calibration never reads this folder (only configs/vehicles/).
name: tethys
description: baseline Tethys with Gazebo's hull and fin structure, for the identification benchmark
base: ../vehicles/tethys.yaml
coefficients:
  Muw: {value: 0.0, source: "Gazebo: enable_coriolis false, no Munk moment"}
  Zuw: {value: 0.0, source: "Gazebo: no hull lift"}
  Mqq: {value: -632.698957, source: "Gazebo: M_qq, the unscaled App. A value"}
  fin_lift_slope: {value: 4.13, source: "Gazebo LiftDrag cla"}
  fin_stall_angle: {value: 0.17, source: "Gazebo LiftDrag alpha_stall"}
  drop_weight_mass: {value: 0.0, source: "Gazebo: no drop weight"}
