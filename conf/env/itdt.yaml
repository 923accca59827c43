# The ITDT environment at the defaults of docs/model.md (ITDTConfig's defaults).
# Every "(low, high)" range is drawn uniformly; low == high fixes the value.
num_uavs: 5
num_sensors: 40
episode_length: 50
area_size: 1000.0          # l (m)
altitude: 50.0             # H (m)
slot_length: 1.0           # tau (s)
uav_frequency: [100.0, 400.0]   # f_n (steps/s), drawn at reset
uav_step_budget: 1.0e6     # S_n (steps), C3
uav_speed: [70.0, 150.0]   # [v_min, v_max] (m/s)
sensor_max_steps: [400.0, 600.0]    # S_r^max, drawn at reset
sensor_min_steps: 0.0      # S_r^min
sensor_max_fidelity: [50.0, 150.0]  # F_r^max, drawn at reset
sensor_min_fidelity: 0.0   # F_r^min (C2)
data_size_kb: [0.0, 24.0]  # s_r,t (KB), drawn every slot
bits_per_kb: 8192
transmit_power: 0.1        # P_r (W)
channel_gain_db: -50.0     # h0 at 1 m (dB); the paper's table says "1 db"
noise_power_dbm: -100.0    # sigma_0^2
bandwidth: 50000.0         # B, one OFDMA sub-channel (Hz)
deadline: 10.0             # D^max (s)
phi_fidelity: 1.0          # phi_1
phi_delay: 5.0             # phi_2
allocation: clipped        # clipped | normalized (eq. 20 literally)
delay: makespan            # makespan (eq. 12) | per_task
distance_features: true    # documented extra observation features
