# Units SI (strain, 1, m, N, N m). Laxity cases are kneesim-laxity/1 protocols run by
# knee_solver.core.protocols.run_laxity (compression through the rig's hip channel, loads ramped
# in increasing magnitude from the unloaded settled state).
name: ch4_natural_laxity
description: 'Natural knee AP and IE laxity at 0 and 90 deg under 36 normal inputs (METHODS 9, ch. 4): reference strain SD
  0.02 and stiffness SD 30 % of ten ligaments, cruciate and collateral attachments SD 1 mm along two anatomical axes (femur:
  anterior, superior; tibia: anterior, medial). Loads up to 134 N / 10 N m on the tibia after settling under 50 N compression.
  Monte Carlo 200 trials and AMV per load case.'
trial:
  specimen: natural
  timeout_s: 900.0
cases:
- name: ap_0deg
  protocol:
    type: laxity
    laxity:
      format: kneesim-laxity/1
      name: ap_0deg
      flexion_deg: [0.0]
      compression_n: 50.0
      settle: {method: newton, approach_step_deg: 30.0, stall_increments: 10000}
      tests:
      - {name: ap, load_kind: ap_force, loads: [-134.0, -67.0, 67.0, 134.0]}
  outputs:
  - ap_0deg_m
- name: ap_90deg
  protocol:
    type: laxity
    laxity:
      format: kneesim-laxity/1
      name: ap_90deg
      flexion_deg: [90.0]
      compression_n: 50.0
      settle: {method: newton, approach_step_deg: 30.0, stall_increments: 10000}
      tests:
      - {name: ap, load_kind: ap_force, loads: [-134.0, -67.0, 67.0, 134.0]}
  outputs:
  - ap_90deg_m
- name: ie_0deg
  protocol:
    type: laxity
    laxity:
      format: kneesim-laxity/1
      name: ie_0deg
      flexion_deg: [0.0]
      compression_n: 50.0
      settle: {method: newton, approach_step_deg: 30.0, stall_increments: 10000}
      tests:
      - {name: ie, load_kind: ie_torque, loads: [-10.0, -5.0, 5.0, 10.0]}
  outputs:
  - ie_0deg_rad
- name: ie_90deg
  protocol:
    type: laxity
    laxity:
      format: kneesim-laxity/1
      name: ie_90deg
      flexion_deg: [90.0]
      compression_n: 50.0
      settle: {method: newton, approach_step_deg: 30.0, stall_increments: 10000}
      tests:
      - {name: ie, load_kind: ie_torque, loads: [-10.0, -5.0, 5.0, 10.0]}
  outputs:
  - ie_90deg_rad
inputs:
- name: amACL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.amACL.reference_strain_delta
- name: plACL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.plACL.reference_strain_delta
- name: pmPCL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.pmPCL.reference_strain_delta
- name: alPCL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.alPCL.reference_strain_delta
- name: sMCL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.sMCL.reference_strain_delta
- name: PMC_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.PMC.reference_strain_delta
- name: LCL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.LCL.reference_strain_delta
- name: PFL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.PFL.reference_strain_delta
- name: PCAP_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.PCAP.reference_strain_delta
- name: OPL_strain
  distribution: normal
  mean: 0.0
  sd: 0.02
  target: ligaments.OPL.reference_strain_delta
- name: amACL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.amACL.stiffness_scale
- name: plACL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.plACL.stiffness_scale
- name: pmPCL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.pmPCL.stiffness_scale
- name: alPCL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.alPCL.stiffness_scale
- name: sMCL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.sMCL.stiffness_scale
- name: PMC_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.PMC.stiffness_scale
- name: LCL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.LCL.stiffness_scale
- name: PFL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.PFL.stiffness_scale
- name: PCAP_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.PCAP.stiffness_scale
- name: OPL_stiffness
  distribution: normal
  mean: 1.0
  sd: 0.3
  target: ligaments.OPL.stiffness_scale
- name: ACL_femoral_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.ACL.femur_shift_anatomical_m.anterior
- name: ACL_femoral_superior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.ACL.femur_shift_anatomical_m.superior
- name: ACL_tibial_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.ACL.tibia_shift_anatomical_m.anterior
- name: ACL_tibial_medial_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.ACL.tibia_shift_anatomical_m.medial
- name: PCL_femoral_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.PCL.femur_shift_anatomical_m.anterior
- name: PCL_femoral_superior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.PCL.femur_shift_anatomical_m.superior
- name: PCL_tibial_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.PCL.tibia_shift_anatomical_m.anterior
- name: PCL_tibial_medial_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.PCL.tibia_shift_anatomical_m.medial
- name: sMCL_femoral_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.sMCL.femur_shift_anatomical_m.anterior
- name: sMCL_femoral_superior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.sMCL.femur_shift_anatomical_m.superior
- name: sMCL_tibial_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.sMCL.tibia_shift_anatomical_m.anterior
- name: sMCL_tibial_medial_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.sMCL.tibia_shift_anatomical_m.medial
- name: LCL_femoral_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.LCL.femur_shift_anatomical_m.anterior
- name: LCL_femoral_superior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.LCL.femur_shift_anatomical_m.superior
- name: LCL_tibial_anterior_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.LCL.tibia_shift_anatomical_m.anterior
- name: LCL_tibial_medial_m
  distribution: normal
  mean: 0.0
  sd: 0.001
  target: ligaments.LCL.tibia_shift_anatomical_m.medial
analyses:
- name: mc
  method: mc
  n_trials: 200
  seed: 4
- name: amv
  method: amv
  levels:
  - 0.05
  - 0.95
report: {}
