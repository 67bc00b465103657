# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998920596552865
    - -0.0010841322801532756
    - -0.000473404748980958
    - -0.00027211854767103305
    - -0.0010841322801560316
    - -0.9215349742004728
    - 0.037301601277101144
    - 0.06091396855607921
    - 0.0004734047489808738
    - -0.03730160127705149
    - 0.9821492987632295
    - -0.03349819449712037
    - -0.000272118547670978
    - 0.06091396855618567
    - 0.03349819449711708
    - 0.9715226829069786
    ss.B:
    - -0.0015097047812066351
    - -0.007347107170250789
    - 0.003225573570798528
    - -0.0019395052040205663
    ss.C:
    - -0.1509704781206662
    - -0.7347107170246467
    - -0.32255735707984295
    - -0.1939505204021066
    ss.D:
    - 0.06979691783555128
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.650449'
    metadata.mu_rp_peak: '0.654024'
    metadata.mu_rs_peak: '0.254334'
    metadata.rs_margin: '3.93184'
    metadata.design_model_sha256: 438d5bc8a8566c31e0293a2f0f701d7e4d55e0d1f6c9d02d9e4ab40d05c83a91
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
