# PI baseline for comparison runs: u = kp e + ki * integral(e) dt, e = lambda_ref - lambda,
# forward-Euler integrator at period_s; same limits, rate limit and safety as the mu-controller.
# Gains are in physical units (no scaling): kp [V per unit lambda], ki [V/s per unit lambda].
/**:
  ros__parameters:
    controller_type: pi
    pi:
      kp: 0.05
      ki: 0.025
    period_s: 0.01
    command:
      # the same limits as the synthesised mu-controllers (scripts/design-controllers.sh):
      # assist only -- loading the engine to pull lambda down to lambda_ref would raise NOx
      min_v: 0.0
      max_v: 0.2
      rate_limit_v_per_s: 1.0
    anti_windup: back_calculation
    feedback_topic: virtual
    reference:
      # lambda_ref(T_ice^opt = torque demand, N_e) from the plant's equilibria (Sec. 6.3)
      source: map
      map_file: lambda_ref_map_cat3176b.yaml
      torque_input: demand
      value: 1.5
    stale_timeout_s: 0.25
    recovery_hold_s: 1.0
    autostart: false
