# lambda-testbed mu-controller parameters, written by `synth` (lambda_mu_controller)
mu_controller:
  ros__parameters:
    controller_type: state_space
    ss.nx: 5
    ss.nu: 1
    ss.ny: 1
    ss.A:
    - 0.9998999160227814
    - 0.0014717543431210184
    - 0.0009603935899280362
    - 0.0003307500020481869
    - -5.025262225571367e-05
    - 0.001471754343123672
    - -0.9192241377098149
    - 0.053525207271597805
    - 0.05644689085419505
    - -0.006257366512073797
    - -0.0009603935899280342
    - -0.05352520727154426
    - 0.9645258946035071
    - -0.03820308334584476
    - 0.004200921062168072
    - 0.00033075000204831696
    - 0.056446890854195714
    - 0.03820308334584276
    - 0.9691892756469758
    - 0.00813752232231611
    - -5.025262225641138e-05
    - -0.006257366512072283
    - -0.004200921062166055
    - 0.008137522322315792
    - 0.9869335386679563
    ss.B:
    - 0.0027210662415720387
    - -0.0189002134660528
    - 0.012355724000104904
    - -0.004666793745797558
    - 0.0006950841247246401
    ss.C:
    - 0.2721066241572134
    - -1.8900213466053148
    - -1.2355724000104304
    - -0.4666793745797683
    - 0.06950841247252686
    ss.D:
    - 0.4483670282044619
    ss.dt: 0.01
    ss.integrator_poles: 0
    period_s: 0.01
    scaling.input: 1.0
    scaling.output: 1.0
    command.min_v: 0.0
    command.max_v: 0.2
    command.rate_limit_v_per_s: 1.0
    metadata.gamma: '2.75431'
    metadata.mu_rp_peak: '2.7781'
    metadata.mu_rs_peak: '2.60977'
    metadata.rs_margin: '0.383176'
    metadata.design_model_sha256: d0c20ee38fd97129de6ac89fa6bdd1757adc8bea40beedd1b69f3083846e2728
    metadata.weights: W_p=Eq6.16(A=0.07,M=2.0,wB=0.17,n=1); W_u=Eq6.16(A=2.0,M=0.175,wB=2.0,n=1); W_n=noise_weight(low=0.01,high=0.1,omega_low=2.0);
      W_G,W_Gd from design model
    metadata.created_by: synth (lambda_mu_controller.synth_cli)
    reference.source: map
    reference.map_file: lambda_ref_map_cat3176b.yaml
    reference.torque_input: demand
