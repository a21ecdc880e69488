# A FASTSim 3 battery-electric vehicle written by hand for the importer's tests: only the keys the
# importer reads, in the layout of FASTSim 3.1's vehicle files (pt_type.BEV.{res,em,transmission},
# chassis, mass_kilograms, pwr_aux_base_watts). Round numbers so that the tests can compute by hand.
---
name: Tiny Test BEV
year: "2024"
pt_type:
  BEV:
    res:
      thrml: None
      pwr_out_max_watts: 150000.0
      energy_capacity_joules: 180000000.0   # 50 kWh
      eff_interp:
        Constant: 0.98
      min_soc: 0.05
      max_soc: 0.95
    em:
      eff_interp_achieved:
        data:
          grid:
            - [0.0, 0.5, 1.0]
          values: [0.90, 0.90, 0.90]
        strategy: Linear
        extrapolate: Error
      pwr_out_max_watts: 100000.0
    transmission:
      eff_interp: 0.95
chassis:
  drag_coef: 0.3
  frontal_area_square_meters: 2.0
  wheel_rr_coef: 0.01
  wheel_inertia_kilogram_square_meters: 0.8
  num_wheels: 4
  wheel_radius_meters: 0.32
  wheel_fric_coef: 0.9
  cargo_mass_kilograms: 100.0
cabin: None
hvac: None
mass_kilograms: 1600.0
pwr_aux_base_watts: 500.0
