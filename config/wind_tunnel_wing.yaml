# A wind-tunnel harvester in SI units: the paper's section (mu = 100, omega = 0.2, ...,
# doc/model.md section 1) built as a physical wing, with the paper's accuracy case
# (plunge mounting, chi = 0.2, r = 1) as its transducer. A params file of the `sim` node
# (`ros2 run harvester_sim sim --ros-args --params-file config/wind_tunnel_wing.yaml`) and
# the --wing FILE of the offline tools (`harvester-sim flutter --wing ...`). The
# relations are doc/model.md section 8. Write doubles with a decimal point (1.0e-7, not
# 1e-7): the parameters are typed, and YAML reads 1e-7 as a string.
#
# What it gives (test/test_wing.py checks these against the package's own analyses):
#   mass per unit span  m = mu pi rho b^2 = 3.85 kg/m, 1.92 kg for the 0.5 m span
#   plunge stiffness    K_h = s m (omega omega_alpha)^2 = 48.1 N/m (0.80 Hz plunge)
#   coupling            theta = sqrt(chi K_h C_p) = 0.98 mN/V
#   load                R = r/(omega_alpha C_p) = 400 kohm
#   flutter             U_F = U*_F b omega_alpha = 6.3069 x 0.1 x 25 = 15.77 m/s (2.18 Hz)
#   at U* = 7 (17.5 m/s): alpha 3.0 deg, plunge 13.2 mm, voltage 65.7 V amplitude,
#                         mean power 5.41 mW into 400 kohm, 2.35 Hz
/**:
  ros__parameters:
    # The physical wing.
    semichord: 0.1        # b [m]: a 0.2 m chord, the size of a typical low-speed
                          # wind-tunnel aeroelastic section (semichords ~0.1 m)
    air_density: 1.225    # rho [kg/m^3]: ISA sea level, 15 C
    capacitance: 1.0e-7   # C_p [F]: 100 nF, a few PZT patches in parallel (one patch
                          # is typically 10-100 nF)
    span: 0.5             # s [m]: a 0.5 m model spanning a small test section
    omega_alpha: 25.0     # pitch natural frequency [rad/s] (3.98 Hz): puts flutter at
                          # 15.8 m/s, inside a small tunnel's range, and plunge at 0.80 Hz
    # The dimensionless case (the node's contract; the SI values above follow from it).
    mounting: plunge      # the transducer on the plunge spring (the paper's Figure 1)
    chi: 0.2              # coupling chi = theta^2/(K_h C_p)
    r: 1.0                # load r = R C_p omega_alpha: R = 400 kohm
    u_star: 7.0           # U* = U/(b omega_alpha): U = 17.5 m/s, 11 % above flutter
