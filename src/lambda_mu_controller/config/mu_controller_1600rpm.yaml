# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998921033401175
    - -0.0005849079102863413
    - -0.0004890292417528692
    - -0.000266718507554116
    - -0.0005849079102869149
    - -0.9769009875459277
    - 0.020950221379314942
    - 0.0309991558973285
    - 0.0004890292417527809
    - -0.020950221379318186
    - 0.9808789328465124
    - -0.03241836769771827
    - -0.00026671850755438246
    - 0.03099915589733517
    - 0.03241836769771924
    - 0.9774615950921384
    ss.B:
    - 0.0015350907996365577
    - 0.004029348097876459
    - -0.0033856165057742516
    - 0.0019215098834152137
    ss.C:
    - 0.15350907996365673
    - 0.40293480978762325
    - 0.3385616505774282
    - 0.19215098834150934
    ss.D:
    - 0.07213719598984343
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.648507'
    metadata.mu_rp_peak: '0.652967'
    metadata.mu_rs_peak: '0.252826'
    metadata.rs_margin: '3.95529'
    metadata.design_model_sha256: 45095ea60db8edf3a9dcb594ebc58cc65dc0608f930c602466c8ba8ddc07535b
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
