# Daphne: a second Tethys-class LRAUV for the synthetic demo archive. The same hull and fins as Tethys
# (tethys.yaml) with a different payload: a little heavier, the centre of gravity a little lower, and a
# different drop weight position. The values are illustrative, not measured on MBARI's Daphne.
name: daphne
description: Tethys-class LRAUV with a heavier payload section (synthetic demo vehicle)
base: tethys.yaml

coefficients:
  mass:          {value: 149.2,   unit: kg, source: "demo archive: Tethys plus 1.3 kg of payload, ballasted neutral"}
  volume:        {value: 0.14556097560975610, unit: m3, source: "demo archive: neutral at mass 149.2 kg in 1025 kg/m3"}
  z_g:           {value: 0.0075,  unit: m,  source: "demo archive: heavier, lower payload"}
  Iyy:           {value: 43.1,    unit: kg*m2, source: "demo archive: longer payload section"}
  Izz:           {value: 43.1,    unit: kg*m2, source: "demo archive: longer payload section"}
  drop_weight_x: {value: -0.16,   unit: m,  source: "demo archive: drop weight further aft"}
