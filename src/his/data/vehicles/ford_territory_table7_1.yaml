# Ford Territory roll-plane half car of thesis Section 7.2 (eq 7.5), anti-roll bar removed.
#  - Table 7.1: total half-car mass 980 kg, wheel distance l = 1.15 m (used here as the
#    track 2t, so t = 0.575 m, as in Table 3.2; eqs 7.2-7.4 use l as a lever arm).
#  - Table 7.3: sprung mass 900 kg, sprung-mass roll inertia 388 kg m^2;
#    so m_u = (980 - 900) / 2 = 40 kg.
#  - Table 7.5: vehicle roll stiffness k_roll = 23.74 kN m/rad and c_s = 2507 N s/m;
#    k_s = k_roll / (2 t^2) = 35902 N/m (suspension springs only, tyre compliance neglected).
#  - The tyre stiffness is not given for this vehicle: 270 kN/m of Table 3.2 is assumed.
#  - k_tr is the torsional spring of an anti-roll system (Table 7.5: anti-roll bar 16.5,
#    20-bar HIS 22.9, 30-bar HIS 26.7 kN m/rad); 0 here (bar removed).
name: ford_territory_table7_1
source: 'Thesis Tables 7.1, 7.3 and 7.5 (Ford Territory, anti-roll bar removed); k_t assumed from Table 3.2'
layout: roll_half_car
parameters:
  m_s:  {value: 900.0, unit: kg, description: sprung mass}
  m_u:  {value: [40.0, 40.0], unit: kg, description: unsprung masses left right}
  I_xx: {value: 388.0, unit: kg*m^2, description: sprung-mass roll inertia}
  t:    {value: 0.575, unit: m, description: half track}
  k_s:  {value: [35902.0, 35902.0], unit: N/m, description: suspension stiffness left right}
  c_s:  {value: [2507.0, 2507.0], unit: N*s/m, description: suspension damping left right}
  k_t:  {value: [270000.0, 270000.0], unit: N/m, description: tyre stiffness (assumed, Table 3.2)}
  k_tr: {value: 0.0, unit: N*m/rad, description: extra roll stiffness of an anti-roll system}
  h_cg: {value: 0.637, unit: m, description: CG height above ground (Table 7.1)}
  h_rc: {value: 0.487, unit: m, description: roll-centre height above ground (Table 7.1)}
