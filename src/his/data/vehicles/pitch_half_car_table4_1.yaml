# Pitch-plane 4-DOF half car of thesis Table 4.1 / eq 4.1. The thesis text we have does not
# carry the printed values of Table 4.1, only that they "are consistent with the parameters
# in Table 3.2". They are therefore reconstructed from Table 3.2 as one half of the SUV:
# m_s = 1800/2, I_yy = 3800/2, front/rear suspension of Table 3.2, one wheel per axle.
# Wheel lists are ordered [front, rear].
name: pitch_half_car_table4_1
source: 'Thesis Table 4.1 (pitch plane), values reconstructed from Table 3.2 as half the SUV'
layout: pitch_half_car
parameters:
  m_s:  {value: 900.0, unit: kg, description: sprung mass (half vehicle)}
  m_u:  {value: [40.0, 40.0], unit: kg, description: unsprung masses front rear}
  I_yy: {value: 1900.0, unit: kg*m^2, description: pitch inertia (half vehicle)}
  l_f:  {value: 1.36, unit: m, description: CG to front axle}
  l_r:  {value: 1.43, unit: m, description: CG to rear axle}
  k_s:  {value: [40000.0, 46500.0], unit: N/m, description: suspension stiffness front rear}
  c_s:  {value: [2500.0, 2500.0], unit: N*s/m, description: suspension damping front rear}
  k_t:  {value: [270000.0, 270000.0], unit: N/m, description: tyre stiffness front rear}
