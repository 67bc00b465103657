# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998914835352866
    - 0.0012304297554725562
    - -0.0004672730490635993
    - 0.00023333656726037027
    - 0.0012304297554732505
    - -0.8933228657403345
    - -0.04412437114111491
    - 0.06506013480005995
    - 0.00046727304906373955
    - 0.04412437114114652
    - 0.9816281833760568
    - 0.031220846890225674
    - 0.00023333656726032162
    - 0.06506013480000396
    - -0.031220846890228065
    - 0.9757098982873142
    ss.B:
    - 0.001539285353265409
    - -0.008475973508601974
    - -0.0032357181933019086
    - -0.0016914143797076106
    ss.C:
    - 0.15392853532654194
    - -0.8475973508604622
    - 0.32357181933020013
    - -0.16914143797072465
    ss.D:
    - 0.0691894568789256
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.648545'
    metadata.mu_rp_peak: '0.652991'
    metadata.mu_rs_peak: '0.252826'
    metadata.rs_margin: '3.9553'
    metadata.design_model_sha256: febf4d6a4be608c9f2e68630ef04d4ec3f401a686e190b06344174fe3b9f63e0
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
