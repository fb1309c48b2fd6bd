kind: mdp
name: mdp-gripper
source: "Section 5.4.2, Figure 5.4 (not printed): the arcs are nfgrip's reading of the text"
description: >
  The gripper's MDP transition graph. The chapter gives the states, the actions, alpha = 0.85,
  beta = 0.12 (rest = 1 - alpha - beta = 0.03), the OK reward c (2500 - F)/2500 (1 + t_OK) with c = 20,
  the -16 punishment of arcs "included for completeness" that should never occur in a trained network,
  "the maximum outdegree of an action node is 3", alpha "into a desired state (OK)", beta "in many cases,
  but not all" into an undesirable one, rewards on transitions into OK, punishments on transitions into
  the undesirable states, and time-dependent rewards that grow with the time spent in the origin state.
  Figure 5.4 itself is not printed: every arc, its probability and its reward below is nfgrip's choice,
  made to satisfy those statements. Magnitudes other than 20, 2500 and -16 are ours.
start: not_touching           # the state on power-up: fingers open

# Classification of the MEASURED readings, first match wins: not_touching, crushing, slipping, OK.
states:
  not_touching:
    description: "no contact: the force signal is zero (a fall from positive to zero after contact is a drop)"
    force_at_most_mn: 0       # mN; the chapter: a drop is detected when the force signal changes to zero
  crushing:
    description: >
      the chapter's operator indicates a crush (it cannot be detected automatically: the force sensor
      saturates at 2500 mN, below the crush force); in simulation the true crush outcome stands in for
      the operator's flag. 'by: force' with 'force_above_mn' classifies from the force reading instead.
    by: operator
  slipping:
    description: "any slip the roller reports (t_OK is 'the time without both slipping and crushing')"
    slip_above_mm_s: 0        # mm/s; the sensor's resolution is 0.5 mm/s, so any nonzero reading
  OK:
    description: "in contact, not slipping, not crushing"

# How an applied motor voltage maps to an action. With the non-back-drivable drive 0 V holds the grip,
# so 'release' means 'not closing': holding at 0 V and opening both count as release.
actions:
  grip: {voltage_above_v: 0.0, description: "closing the fingers"}
  release: {description: "holding (0 V) or opening"}

parameters: {alpha: 0.85, beta: 0.12}   # the chapter's values; rest = 1 - alpha - beta = 0.03
ok_reward: {c: 20, f_max_mn: 2500}      # c (F_max - F)/F_max (1 + t_OK); F = measured force, mN
never_expected_reward: -16              # arcs written 'never', and any observed transition with no arc

# Rewards: a number is fixed; {timed: r} is r (1 + t), t = time spent in the ORIGIN state, s;
# 'ok' is the chapter's OK reward; 'never' is never_expected_reward.
# Time scaling (the chapter: "increasing the reward for moving to the OK state according to the length
# of time spent in an undesirable state, and conversely for punishments"): recoveries into OK are timed
# by the time spent in the bad state; staying in a bad state is punished more the longer it lasts;
# losing OK to slipping is punished more the longer OK had lasted. Drops and crushes are fixed.
arcs:
  # not_touching: gripping makes contact (alpha: held, beta: slipping) or not yet (rest)
  - {from: not_touching, action: grip, to: OK, probability: alpha, reward: 10, note: "contact, held"}
  - {from: not_touching, action: grip, to: slipping, probability: beta, reward: -2, note: "contact, slipping"}
  - {from: not_touching, action: grip, to: not_touching, probability: rest, reward: {timed: -1},
     note: "still no contact; grows with the time without it"}
  - {from: not_touching, action: release, to: not_touching, probability: 1, reward: never,
     note: "not closing with nothing held: never in a trained network (Table 5.1: force Z gives VVL)"}
  # slipping: gripping recovers (alpha), keeps slipping (beta) or loses the object anyway (rest)
  - {from: slipping, action: grip, to: OK, probability: alpha, reward: {timed: 5},
     note: "recovered; grows with the time spent slipping"}
  - {from: slipping, action: grip, to: slipping, probability: beta, reward: {timed: -2},
     note: "still slipping; grows with the time spent slipping"}
  - {from: slipping, action: grip, to: not_touching, probability: rest, reward: -10,
     note: "dropped despite gripping"}
  # slipping: not closing mostly loses the object (alpha): never in a trained network
  - {from: slipping, action: release, to: not_touching, probability: alpha, reward: never,
     note: "released a slipping object: dropped"}
  - {from: slipping, action: release, to: slipping, probability: beta, reward: {timed: -4},
     note: "still slipping, not closing"}
  - {from: slipping, action: release, to: OK, probability: rest, reward: 2, note: "the slip stopped by itself"}
  # crushing: easing off recovers (alpha); squeezing on is never expected
  - {from: crushing, action: grip, to: crushing, probability: 1, reward: never,
     note: "closing on a crushing object: never in a trained network (Table 5.1: force L gives NVS)"}
  - {from: crushing, action: release, to: OK, probability: alpha, reward: {timed: 5},
     note: "eased off; grows with the time spent crushing"}
  - {from: crushing, action: release, to: crushing, probability: beta, reward: {timed: -4},
     note: "still crushing"}
  - {from: crushing, action: release, to: slipping, probability: rest, reward: -2, note: "eased off too far"}
  # OK: both actions earn the chapter's OK reward when the grip stays OK (alpha)
  - {from: OK, action: grip, to: OK, probability: alpha, reward: ok, note: "the chapter's R(S3, S3, GRIP)"}
  - {from: OK, action: grip, to: crushing, probability: beta, reward: -8, note: "squeezed too hard"}
  - {from: OK, action: grip, to: slipping, probability: rest, reward: {timed: -1},
     note: "disturbed; grows with the time OK had lasted"}
  - {from: OK, action: release, to: OK, probability: alpha, reward: ok, note: "the chapter's R(S3, S3, RELEASE)"}
  - {from: OK, action: release, to: slipping, probability: beta, reward: {timed: -1},
     note: "eased off or disturbed; grows with the time OK had lasted"}
  - {from: OK, action: release, to: not_touching, probability: rest, reward: never,
     note: "let go of a held object: never in a trained network"}

# Value iteration (nfgrip mdp solve): the discount and the nominal point of the time-scaled rewards.
solve:
  gamma: 0.47            # the chapter's discount
  time_in_state_s: 0.0   # s in the origin state: the rewards' base magnitudes
  force_mn: 1000         # mN, for the OK reward (a 0.1 kg object needs 817.5 mN at mu_s 0.6)
