# Ford SUV of thesis Table 3.2 ("Parameters and their values of the 10-DOF vehicle dynamic
# model"); the default vehicle. Values in SI units; per-wheel lists are ordered
# [FL, FR, RL, RR] (wheels 1..4). Table 3.2 gives k_s1,2 = 40 kN/m (front) and
# k_s3,4 = 46.5 kN/m (rear); the front/rear assignment follows from the mode shapes of
# Table 3.3 (wheels 1,2 move together in the pitch mode, i.e. they are the front axle).
name: suv_table3_2
source: 'Thesis Table 3.2 (Ford SUV, obtained by the drop tests of Section 7.2)'
layout: full_car
parameters:
  m_s:    {value: 1800.0, unit: kg, description: sprung mass}
  m_u:    {value: [40.0, 40.0, 40.0, 40.0], unit: kg, description: unsprung masses FL FR RL RR}
  I_xx:   {value: 780.0, unit: kg*m^2, description: sprung-mass roll inertia about x}
  I_yy:   {value: 3800.0, unit: kg*m^2, description: sprung-mass pitch inertia about y}
  I_zz:   {value: 4050.0, unit: kg*m^2, description: sprung-mass yaw inertia about z}
  I_xz:   {value: 99.0, unit: kg*m^2, description: sprung-mass product of inertia x-z}
  I_zz_u: {value: 1.0, unit: kg*m^2, description: unsprung-mass yaw inertia about z}
  l_f:    {value: 1.36, unit: m, description: CG to front axle}
  l_r:    {value: 1.43, unit: m, description: CG to rear axle}
  t_f:    {value: 0.575, unit: m, description: half track front}
  t_r:    {value: 0.575, unit: m, description: half track rear}
  h_s:    {value: 0.33, unit: m, description: height of sprung-mass CG above the roll axis}
  k_s:    {value: [40000.0, 40000.0, 46500.0, 46500.0], unit: N/m, description: suspension spring stiffness}
  c_s:    {value: [2500.0, 2500.0, 2500.0, 2500.0], unit: N*s/m, description: suspension damping}
  k_t:    {value: [270000.0, 270000.0, 270000.0, 270000.0], unit: N/m, description: tyre vertical stiffness}
