# Motion-mode energy method (MEM) output for one state sample (thesis eqs 3.9-3.16, Table 3.1).
# Arrays of length 7 are indexed by the mode constants below (the order of thesis Table 3.3).
# Modes are labelled from their mode shapes, never from eigenvalue order.

uint8 BODY_ROLL=0
uint8 BODY_PITCH=1
uint8 BODY_BOUNCE=2
uint8 WHEEL_BOUNCE=3
uint8 WHEEL_ROLL=4
uint8 WHEEL_PITCH=5
uint8 ARTICULATION=6
uint8 NUM_MODES=7
# dominant_mode when the total energy is below min_total_energy (no mode dominates)
uint8 NO_DOMINANT_MODE=255

# Energy classes of thesis Table 3.1 (thresholds alpha < beta, in J)
uint8 VIBRATION=0             # e < alpha
uint8 VIB_MOTION=1            # alpha <= e <= beta
uint8 EXT_MOTION=2            # e > beta (Table 3.1: "> beta")

std_msgs/Header header        # copied from the source VehicleState
string model_id               # copied from the source VehicleState
uint64 sample_index           # copied from the source VehicleState

float64[7] kinetic            # kinetic energy per mode, e_k,i (J), eq 3.12
float64[7] potential          # potential energy per mode, e_p,i (J), eq 3.13
float64[7] energy             # e_i = e_k,i + e_p,i (J), eq 3.14
float64[7] ratio              # eta_i = e_i / E (-), eq 3.16; sums to 1, all 0 when no mode dominates
float64 total_energy          # E = sum of e_i (J), eq 3.15
uint8 dominant_mode           # argmax of ratio, or NO_DOMINANT_MODE
uint8 energy_class            # class of the dominant mode's energy (VIBRATION when none dominates)
uint8[7] mode_class           # class of each mode's energy
float64 alpha                 # vibration / vib-motion threshold used (J)
float64 beta                  # vib-motion / ext-motion threshold used (J)
