kind: limiter
name: limiter-5.6
source: "Section 5.6.4, Figure 5.21: controller (1) = the hierarchy of Tables 5.4/5.5, controller (2) = Table 5.6"
description: >
  The hierarchical controller with acceleration control: controller (1) sets the motor voltage;
  controller (2) reads the fingertip force and the voltage controller (1) applies and gives |a_max|,
  which limits the arm: a = min(|a_max|, |a_d|) sgn(a_d), a_d the path planner's desired acceleration.
controller: hierarchy-5.4-5.5
limiter: table-5.6
