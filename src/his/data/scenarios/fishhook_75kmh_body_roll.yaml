# NHTSA fishhook (Fishhook 1a) at 75 km/h, body-roll-mode excitation: 10 mm out-of-phase left/right sines at 1.28 Hz.
# Amplitude A = 6.5 delta_0.3g (NHTSA), computed for the car at build time (docs/scenarios.md).
name: fishhook_75kmh_body_roll
description: 'NHTSA fishhook at 75 km/h, body-roll-mode excitation: 10 mm out-of-phase left/right sines at 1.28 Hz'
source: 'thesis Section 3.6.5, Figures 3.10-3.15; NHTSA DOT HS 809 513 (Fishhook 1a)'
vehicle: suv_table3_2
speed_kmh: 75.0
duration_s: 5.0
dt_s: 0.001
road:
  type: sine             # four-post-style time road, eq 3.18 without noise
  amplitude_m: [0.01, -0.01, 0.01, -0.01]   # FL FR RL RR: left and right out of phase (roll pattern)
  frequency_hz: 1.28
  phase_rad: [0.0, 0.0, 0.0, 0.0]
driver:
  type: fishhook
  amplitude_deg: nhtsa   # A = 6.5 delta_0.3g of the car (his.manoeuvre.calibrate): 113 deg
  rate_deg_s: 720.0      # NHTSA
  dwell_s: 0.25          # NHTSA Fishhook 1a
  hold_s: 3.0            # NHTSA
  t_start_s: 0.5         # thesis Section 4.7.2: the manoeuvre starts at 0.5 s
  direction: 1           # left first
mem: {alpha_J: 20.0, beta_J: 1000.0}
