# Ground-truth energies and powers of the JIMI simulator (jimi_sim; thesis 3.6, Fig 3.8).
# Published on simulator/ground_truth/energy. Energies [J], powers [W].
# balance = total - (work_in + contact_work + external_work - dissipated - impact_loss) stays
# constant when the simulation conserves energy correctly.

std_msgs/Header header      # stamp: sim time of the state

float64 kinetic             # links, 1/2 v^T M v [J]
float64 potential           # gravity, m g z_com [J]
float64 spring              # HypoSEA springs V_e (4.8) [J]
float64 inductor            # 1/2 L_m i_m^2, both motors [J]
float64 rotor_kinetic       # 1/2 I_r thetadot_r^2, both rotors [J]
float64 ground              # soft-ground spring energy [J] (0 for rigid ground)
float64 total               # kinetic + potential + spring + inductor + rotor_kinetic [J]

float64 work_in             # electrical input (hyposea) or joint-torque work (ideal) since reset [J]
float64 dissipated          # resistance + viscous/dry friction since reset [J]
float64 contact_work        # work of the ground force on the foot since reset [J]
float64 external_work       # work of pushes since reset [J]
float64 impact_loss         # kinetic energy removed by impacts since reset [J]
float64 balance             # see the header comment [J]

float64 power_input         # [W]
float64 power_dissipation   # [W]
float64 power_contact       # [W]
float64 power_external      # [W]
float64 power_joint_hip     # joint torque x joint velocity, hip [W]
float64 power_joint_knee    # [W]
