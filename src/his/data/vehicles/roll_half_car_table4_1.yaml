# Roll-plane 4-DOF half car of thesis Table 4.1 / eq 7.5. The printed values of Table 4.1
# are not legible in our copy of the thesis; they are reconstructed from Table 3.2 as one
# half of the SUV: m_s = 1800/2, I_xx = 780/2 (cf. Table 7.3: 900 kg, 388 kg m^2), suspension
# stiffness the mean of the front and rear values of Table 3.2. Wheel lists are [left, right].
name: roll_half_car_table4_1
source: 'Thesis Table 4.1 (roll plane), values reconstructed from Table 3.2 as half the SUV'
layout: roll_half_car
parameters:
  m_s:  {value: 900.0, unit: kg, description: sprung mass (half vehicle)}
  m_u:  {value: [40.0, 40.0], unit: kg, description: unsprung masses left right}
  I_xx: {value: 390.0, unit: kg*m^2, description: roll inertia (half vehicle)}
  t:    {value: 0.575, unit: m, description: half track}
  k_s:  {value: [43250.0, 43250.0], unit: N/m, description: suspension stiffness left right}
  c_s:  {value: [2500.0, 2500.0], unit: N*s/m, description: suspension damping left right}
  k_t:  {value: [270000.0, 270000.0], unit: N/m, description: tyre stiffness left right}
  k_tr: {value: 0.0, unit: N*m/rad, description: extra roll stiffness of an anti-roll system}
