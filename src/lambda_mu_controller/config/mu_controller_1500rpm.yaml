# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998918917035888
    - 0.0011514606779286145
    - -0.0004823141217939939
    - 0.0002411971405231967
    - 0.0011514606779306782
    - -0.9109241053825915
    - -0.04084311390236846
    - 0.058409253048712195
    - 0.00048231412179412775
    - 0.04084311390242337
    - 0.981132175704191
    - 0.03131670838164409
    - 0.00024119714052273653
    - 0.058409253048601444
    - -0.03131670838164788
    - 0.9762998464978391
    ss.B:
    - 0.001497161963672766
    - -0.00773011462145796
    - -0.003256514816305304
    - -0.0017043231255326015
    ss.C:
    - 0.14971619636727415
    - -0.7730114621463052
    - 0.32565148163054736
    - -0.1704323125531914
    ss.D:
    - 0.06887748768118608
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.645047'
    metadata.mu_rp_peak: '0.649035'
    metadata.mu_rs_peak: '0.24544'
    metadata.rs_margin: '4.07431'
    metadata.design_model_sha256: bfa2b8969448b6cd63ce25486fb1a67d90dca521ed9747fa441ab53c4010a53e
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
