# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 4
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998922675936338
    - -0.0007867808694951159
    - 0.0004954702469454283
    - 0.0002605556031966376
    - -0.0007867808694969414
    - -0.959436661020491
    - -0.0278951749766511
    - -0.03995366552931239
    - -0.0004954702469455941
    - 0.02789517497662912
    - 0.9806765834824143
    - -0.032010598267089185
    - 0.0002605556031962381
    - -0.039953665529357925
    - 0.032010598267088575
    - 0.9772520967642815
    ss.B:
    - -0.0014946458400366127
    - -0.005281901781198601
    - -0.003344807847780508
    - 0.0018343438140603768
    ss.C:
    - -0.1494645840036593
    - -0.5281901781196645
    - 0.33448078477804744
    - 0.18343438140605048
    ss.D:
    - 0.07057290777033823
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '0.645057'
    metadata.mu_rp_peak: '0.648964'
    metadata.mu_rs_peak: '0.245442'
    metadata.rs_margin: '4.07428'
    metadata.design_model_sha256: 58d6a4f460f8231878454deaa7e9f00f3928f3b8425c9916f75b39309dc68d25
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
