# Physical ranges of the logged variables, in SI after unit conversion (pipeline/archive/ranges.py).
# A sample outside its variable's range is not a measurement: it is masked and counted in the provenance
# (out_of_range_samples.<variable>). When more than max_outlier_fraction of a series is outside,
# the series is not in the unit it claims, or the sensor is broken: the log is refused in one line naming
# the file, the variable and the range. Variables not listed here are not range-checked.
# A range is either fixed (min, max) or taken from the log's vehicle file (configs/vehicles/<vehicle>.yaml):
# symmetric_limit (± that coefficient) or vehicle_min / vehicle_max, widened by margin.

screening:
  max_outlier_fraction: 0.01        # project choice: isolated spikes (e.g. 1e30) are at most 1 % of a series;
                                    # more than that is a series in the wrong unit or a broken sensor [-]
  max_out_of_order_fraction: 0.5    # project choice: when more than half of a series' timestamps must be dropped
                                    # to make time increase, the clock runs backwards: refused, not repaired [-]

ranges:
  pitch:
    {min: -3.141592653589793, max: 3.141592653589793, max_span: 3.141592653589793, unit: rad,
     source: "Euler pitch lies in [-pi/2, pi/2] (Fossen 2021, Sec. 2.2.1); +-pi admits any logged wrapping, and a series spanning more than pi is not in radians"}
  roll:
    {min: -3.141592653589793, max: 3.141592653589793, unit: rad,
     source: "Euler roll lies in [-pi, pi] (Fossen 2021, Sec. 2.2.1)"}
  heading:
    {min: -6.283185307179586, max: 6.283185307179586, unit: rad,
     source: "heading is logged in [-pi, pi] or [0, 2 pi]; beyond +-2 pi it is not in radians"}
  depth:
    {min: -5.0, max: 6000.0, unit: m,
     source: "MBARI LRAUV: rated to 300 m (Tethys), 6000 m bounds any AUV sensor; -5 m admits a pressure-sensor offset and waves at the surface"}
  elevator:
    {symmetric_limit: elevator_limit, margin: 0.08726646259971647, unit: rad,
     source: "the vehicle file's elevator_limit plus 5 deg for servo overshoot and sensor offset (project choice)"}
  mass_position:
    {vehicle_min: mass_position_min, vehicle_max: mass_position_max, margin: 0.02, unit: m,
     source: "the vehicle file's battery travel plus 20 mm: the LRAUV app's testPitchMass log moves the battery to -0.028 m (tests/data/lrauv-app-csv)"}
  propeller_rate:
    {min: -100.0, max: 100.0, unit: rad/s,
     source: "project choice: about 950 rpm, three times the Tethys cruise rate of 31.4 rad/s (configs/vehicles/tethys.yaml speed_per_prop_rate)"}
  buoyancy_volume:
    {min: 0.0, max: 0.001, unit: m3,
     source: "LRAUV buoyancy engine: neutral near 500 cc (tests/data/lrauv-app-csv); project choice: a position outside 0-1000 cc is not in cc"}
  temperature:
    {min: -2.5, max: 40.0, unit: degC,
     source: "sea water: freezing near -1.9 degC at 35 PSS-78 (TEOS-10 Manual, 2010) to about 35 degC in the warmest seas; a margin each side"}
  salinity:
    {min: 0.0, max: 42.0, unit: "1e-3",
     source: "practical salinity of the open ocean 32-38 PSS-78, up to about 41 in the Red Sea; 0 admits fresh water"}
