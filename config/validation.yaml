# `mpcd validate` cases into results/tables/validation.{parquet,csv} (one job per case), at the
# papers' fluid parameters (README "Validation"); each case runs 0.5-2 minutes on one core.
study: validation
validation:
  cases:
    - {name: srd_shear, case: shear, rule: srd, n0: 10, dt: 0.1}
    - {name: at_shear, case: shear, rule: at, n0: 10, dt: 0.1}
    - {name: at_poiseuille, case: poiseuille, rule: at, n0: 10, dt: 0.1}
    - {name: at_a_shear, case: shear, rule: at_a, n0: 10, dt: 0.02}
    - {name: extended_shear, case: shear, rule: extended, n0: 20, dt: 0.005, c: 0.01}
    - {name: extended_eos, case: eos, rule: extended, n0: 20, dt: 0.005, c: 0.01, probability: bounded, compressibility: true}
