kind: hierarchy
name: hierarchy-5.4-5.5
source: "Section 5.6.3, Figure 5.18: subnetwork A = Table 5.4, subnetwork B = Table 5.5"
description: >
  The hierarchical controller with acceleration feedback: V = V_A (1 + b_B), V_A from slip and force
  (Table 5.4), b_B the percentage increase from the end effector's measured vertical acceleration
  (Table 5.5, seven sets NL..L). 160 + 28 = 188 possible rules.
a: table-5.4
b: table-5.5
output_range: [-5, 5]
