# Do-no-harm diagnosis (issue 20, item 5; docs/robustness.md): the active HIS against the
# passive car on the cases of controller_robustness_2core.yaml where it was most worse
# (random road, 2 Hz ground excitation, bump, brake + steer over the class C road), nominal
# and with the +-20 % sprung-mass error, first 2 s of each. The servo-flow columns
# (flow_demand_peak, time_flow_saturated, servo/command_pressure_peak) say whether the
# strut motion asked the servo valve for more than its rated flow.
# 4 scenarios x 3 perturbations x 2 architectures = 24 cases.
name: do_no_harm_flow
duration_s: 2.0
dt_s: 0.001
vehicles: [suv_table3_2]
scenarios:
  - iso8608_C_80kmh
  - ground_excitation_2hz
  - bump_20kmh
  - brake_steer_iso_c_80kmh
architectures: [passive, active_his]
perturbations:
  - {}
  - {mass_pct: -20}
  - {mass_pct: 20}
seeds: [0]
metrics: all
