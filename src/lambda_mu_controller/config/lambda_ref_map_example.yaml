# Example lambda_ref(T_ice, N_e) map for reference.source: map (thesis Sec. 6.3).
# ILLUSTRATIVE numbers, not the thesis' map (it publishes none): lean at part load, towards
# lambda ~ 1.5 at full load (448 kW at 2300 rpm = 1860 N*m). Rows: T_ice_Nm [N*m];
# columns: N_e_rad_s [rad/s] (1000, 1300, 1600, 1900, 2300 rpm). Bilinear, clamped at the edges.
T_ice_Nm: [0.0, 300.0, 600.0, 900.0, 1200.0, 1500.0, 1860.0]
N_e_rad_s: [104.7198, 136.1357, 167.5516, 198.9675, 240.8554]
lambda_ref:
- [4.05, 4.073, 4.096, 4.119, 4.15]
- [2.957, 2.98, 3.003, 3.026, 3.057]
- [2.323, 2.346, 2.37, 2.393, 2.423]
- [1.956, 1.979, 2.002, 2.025, 2.056]
- [1.743, 1.766, 1.79, 1.813, 1.843]
- [1.62, 1.643, 1.666, 1.689, 1.72]
- [1.538, 1.561, 1.585, 1.608, 1.638]
