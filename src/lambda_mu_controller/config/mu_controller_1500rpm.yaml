# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998924535940381
    - 0.0010004889392653206
    - -0.0005070079636219693
    - -0.0002461415443827434
    - 0.0010004889392694883
    - -0.9367844203563728
    - -0.03504173638825378
    - -0.0477069841216493
    - 0.0005070079636221511
    - 0.035041736388250457
    - 0.9804312328448668
    - -0.030916238435777864
    - -0.0002461415443823294
    - -0.04770698412165603
    - 0.030916238435777933
    - 0.9788217150893466
    ss.B:
    - 0.0014522819365237708
    - -0.006532587284389204
    - -0.0033302086743268173
    - 0.001692686325000155
    ss.C:
    - 0.1452281936523785
    - -0.6532587284388902
    - 0.3330208674326814
    - 0.16926863250001606
    ss.D:
    - 0.06960038292627257
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.643197'
    metadata.mu_rp_peak: '0.649719'
    metadata.mu_rs_peak: '0.237885'
    metadata.rs_margin: '4.20371'
    metadata.design_model_sha256: 2cd2bda78e65258b014e7700fa481ebe34421219104f12217f495ccdeeff0543
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
