# SHOP-VRB2: the 26 household models in 10 categories (MuBlE `object_properties_ns_ap.json`).
# Dimensions are real-world metres at the bigger size; the smaller size is 0.75x (0.45 / 0.6).
# colour "palette" = drawn from the 7-colour palette. See docs/catalog.md for every field.
dataset: shop-vrb2
size_scales: {bigger: 0.6, smaller: 0.45}
objects:
  - {key: baking_tray1, name: baking tray, shape: flat, weight_g: 600, flags: [stack_base],
     geometry: {fn: open_box, length: 0.32, width: 0.22, height: 0.022, wall: 0.004},
     material: metal, colour: gray, sizes: [large]}
  - {key: baking_tray2, name: baking tray, shape: flat, weight_g: 500, flags: [stack_base],
     geometry: {fn: open_box, length: 0.30, width: 0.20, height: 0.03, wall: 0.006},
     material: metal, colour: gray, alternative: {material: rubber, colour: palette}, sizes: [large, medium-sized]}
  - {key: bowl1, name: bowl, shape: hemisphere, weight_g: 280, flags: [stackable, stack_base, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.035, 0], [0.055, 0.012], [0.068, 0.035], [0.074, 0.062]]},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: bowl2, name: bowl, shape: hemisphere, weight_g: 300, flags: [stackable, stack_base, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.04, 0], [0.06, 0.01], [0.074, 0.03], [0.079, 0.058]]},
     material: ceramic, colour: white, sizes: [medium-sized, small]}
  - {key: bowl3, name: bowl, shape: hemisphere, weight_g: 325, flags: [stackable, stack_base, pickupable],
     geometry: {fn: vessel, thickness: 0.006, profile: [[0.038, 0], [0.062, 0.015], [0.072, 0.04], [0.075, 0.068]]},
     material: ceramic, colour: brown, alternative: {material: plastic, colour: palette}, sizes: [medium-sized]}
  - {key: chopping_board1, name: chopping board, shape: cuboid, weight_g: 1200, flags: [stack_base],
     geometry: {fn: box, length: 0.30, width: 0.20, height: 0.02},
     material: wooden, colour: brown, sizes: [large, medium-sized]}
  - {key: chopping_board2, name: chopping board, shape: cuboid, weight_g: 600, flags: [stack_base],
     geometry: {fn: box, length: 0.28, width: 0.19, height: 0.012},
     material: plastic, colour: palette, alternative: {material: rubber, colour: palette}, sizes: [large]}
  - {key: chopping_board3, name: chopping board, shape: irregularly shaped, weight_g: 800, flags: [stack_base],
     geometry: {fn: paddle, length: 0.24, width: 0.18, thickness: 0.02, handle_length: 0.07, handle_width: 0.04},
     material: wooden, colour: brown, sizes: [large]}
  - {key: food_box1, name: food box, shape: irregularly shaped, weight_g: 375, flags: [stack_base],
     geometry: {fn: box, length: 0.16, width: 0.11, height: 0.07, lid_height: 0.012, lid: {colour: white, material: plastic}},
     material: plastic, colour: palette, sizes: [medium-sized]}
  - {key: food_box2, name: food box, shape: cylindrical, weight_g: 350, flags: [stack_base],
     geometry: {fn: cylinder, diameter: 0.10, height: 0.11, cap_height: 0.012, cap_diameter: 0.104, cap: {colour: white, material: plastic}},
     material: plastic, colour: palette, sizes: [medium-sized, small]}
  - {key: glass1, name: glass, shape: cylindrical, weight_g: 140, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.004, profile: [[0.031, 0], [0.036, 0.12]]},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: glass2, name: glass, shape: cylindrical, weight_g: 120, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.0035, profile: [[0.033, 0], [0.034, 0.11]]},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: glass3, name: glass, shape: cylindrical, weight_g: 100, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.0035, profile: [[0.028, 0], [0.037, 0.10]]},
     material: glass, colour: transparent, alternative: {material: plastic, colour: palette}, sizes: [medium-sized, small]}
  - {key: glass4, name: glass, shape: cylindrical, weight_g: 110, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.004, profile: [[0.03, 0], [0.032, 0.06], [0.036, 0.13]]},
     material: glass, colour: transparent, alternative: {material: plastic, colour: palette}, sizes: [medium-sized]}
  - {key: glass5, name: glass, shape: cuboid, weight_g: 100, flags: [stackable, pickupable],
     geometry: {fn: open_box, length: 0.065, width: 0.065, height: 0.10, wall: 0.004},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: mug1, name: mug, shape: cylindrical, weight_g: 140, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.036, 0], [0.04, 0.095]],
                handle: {width: 0.012, reach: 0.03, bottom: 0.02, top: 0.08}},
     material: ceramic, colour: palette, sizes: [medium-sized, small]}
  - {key: mug2, name: mug, shape: cylindrical, weight_g: 160, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.04, 0], [0.04, 0.09]],
                handle: {width: 0.012, reach: 0.028, bottom: 0.018, top: 0.075}},
     material: ceramic, colour: black, sizes: [medium-sized]}
  - {key: mug3, name: mug, shape: cylindrical, weight_g: 180, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.006, profile: [[0.034, 0], [0.042, 0.1]],
                handle: {width: 0.013, reach: 0.032, bottom: 0.02, top: 0.085}},
     material: ceramic, colour: red, sizes: [medium-sized]}
  - {key: plate1, name: plate, shape: flat, weight_g: 480, flags: [stack_base],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.07, 0], [0.095, 0.012], [0.11, 0.022]]},
     material: ceramic, colour: white, sizes: [medium-sized]}
  - {key: plate2, name: plate, shape: flat, weight_g: 440, flags: [stack_base],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.065, 0], [0.09, 0.014], [0.105, 0.024]]},
     material: ceramic, colour: palette, sizes: [medium-sized, small]}
  - {key: soda_can, name: soda can, shape: cylindrical, weight_g: 200, flags: [stackable, pickupable],
     geometry: {fn: cylinder, diameter: 0.066, height: 0.122},
     material: metal, colour: palette, sizes: [medium-sized]}
  - {key: thermos1, name: thermos, shape: cylindrical, weight_g: 400, flags: [pickupable],
     geometry: {fn: cylinder, diameter: 0.07, height: 0.22, cap_height: 0.04, cap_diameter: 0.066, cap: {colour: black, material: plastic}},
     material: metal, colour: palette, sizes: [medium-sized]}
  - {key: thermos2, name: thermos, shape: cylindrical, weight_g: 380, flags: [pickupable],
     geometry: {fn: cylinder, diameter: 0.072, height: 0.2, cap_height: 0.035, cap_diameter: 0.07, cap: {colour: gray, material: plastic}},
     material: plastic, colour: palette, alternative: {material: metal, colour: metallic}, sizes: [medium-sized]}
  - {key: wine_glass1, name: wine glass, shape: irregularly shaped, weight_g: 170, flags: [pickupable],
     geometry: {fn: vessel, thickness: 0.003, profile: [[0.012, 0], [0.035, 0.03], [0.04, 0.065], [0.035, 0.1]],
                stem: {foot_radius: 0.035, foot_height: 0.004, stem_radius: 0.005, stem_height: 0.08}},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: wine_glass2, name: wine glass, shape: irregularly shaped, weight_g: 180, flags: [pickupable],
     geometry: {fn: vessel, thickness: 0.003, profile: [[0.01, 0], [0.038, 0.035], [0.042, 0.075], [0.04, 0.095]],
                stem: {foot_radius: 0.036, foot_height: 0.004, stem_radius: 0.005, stem_height: 0.07}},
     material: glass, colour: transparent, alternative: {material: plastic, colour: palette}, sizes: [medium-sized]}
  - {key: wine_glass3, name: wine glass, shape: irregularly shaped, weight_g: 190, flags: [pickupable],
     geometry: {fn: vessel, thickness: 0.003, profile: [[0.015, 0], [0.03, 0.03], [0.033, 0.09], [0.03, 0.12]],
                stem: {foot_radius: 0.033, foot_height: 0.004, stem_radius: 0.005, stem_height: 0.06}},
     material: glass, colour: transparent, sizes: [medium-sized]}
