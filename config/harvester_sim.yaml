# Default configuration of the live harvester (`make run`, `ros2 run harvester_sim sim
# --ros-args --params-file config/harvester_sim.yaml`). Write doubles with a decimal
# point (7.0, not 7): the parameters are typed. `ros2 param describe /harvester_sim NAME`
# gives each range and meaning; README.md, "The live harvester node (`sim`)", has the
# full table (Parameters) and the change rules.
/**:
  ros__parameters:
    model: nfom                 # nfom | nrom | both (read-only)
    u_star: 7.0                 # reduced velocity U* (flutter at 6.307 for this harvester)
    chi: 0.2                    # coupling
    r: 1.0                      # load resistance R C_p omega_alpha
    mounting: plunge            # plunge | pitch | flap
    treatment: reproject        # NROM: reproject | expand
    basis: critical,second      # NROM basis (the paper's four states)
    u_ref: 7.0                  # NROM construction point
    dt: 0.05                    # Heun step in tau
    omega_alpha: 10.0           # pitch natural frequency [rad/s]: tau = U* omega_alpha t
    real_time_factor: 1.0       # 1 = real time, 0 = as fast as possible
    sample_rate: 50.0           # samples per simulated second
    divergence_bound: 10000.0   # stop the march beyond this |state|
    start_paused: false
    marker_rate: 30.0           # section markers per wall second (0 disables them)
    frame_id: harvester         # header frame of the markers
    # log_path: runs/my_run      # a bag folder (default runs/harvester_sim-<UTC>) or x.mcap; "" disables
