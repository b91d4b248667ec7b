# Generalisation levels: the test splits that `shopvrb2 generate --levels` writes beside train/val/test.
# Each level is one private test split named `name` (`shopvrb2 evaluate --split NAME`), drawn from scene
# indices after the i.i.d. splits, `--level-episodes` episodes per family. `held_out` is what the manifest
# and the dataset card say about it. docs/levels.md describes every level and how it is held out.
levels:
  - name: novel_placements
    number: 1
    kind: placements
    title: novel placements
    held_out: new layouts of i.i.d. objects, attributes and phrasings (the i.i.d. test distribution on unseen scene seeds)

  - name: heldout_combinations
    number: 2
    kind: combinations
    title: held-out attribute combinations
    held_out: >-
      the (object, material, colour) combinations listed in templates/heldout/levels.yaml never occur in train, val, test or any other level
      (such objects are redrawn there); every scene of this level holds one, and its task refers to it
    # (name, material) -> palette colours held out. Only palette-drawn appearances are held out, so every
    # catalog model, every colour and every material still occurs in train.
    combinations:
      - {name: mug, material: ceramic, colours: [blue, green]}
      - {name: plate, material: ceramic, colours: [red, yellow]}
      - {name: bowl, material: plastic, colours: [cyan, purple]}
      - {name: food box, material: plastic, colours: [brown, blue]}
      - {name: glass, material: plastic, colours: [red, green]}
      - {name: soda can, material: metal, colours: [yellow, purple]}
      - {name: thermos, material: metal, colours: [cyan, red]}
      - {name: thermos, material: plastic, colours: [green, brown]}
      - {name: chopping board, material: plastic, colours: [purple, yellow]}
      - {name: chopping board, material: rubber, colours: [red, cyan]}
      - {name: baking tray, material: rubber, colours: [green, blue]}
      - {name: wine glass, material: plastic, colours: [brown, yellow]}

  - name: heldout_phrasings
    number: 3
    kind: phrasings
    title: held-out phrasings and synonyms
    held_out: >-
      every instruction is worded with a sentence frame and value synonyms of templates/heldout/phrasings.yaml,
      which the generator never uses for the other splits (same scenes and programs as the i.i.d. test distribution)

  - name: heldout_instances
    number: 4
    kind: instances
    title: held-out object instances
    held_out: >-
      new procedural variants of the catalog's categories (other proportions and handles,
      shopvrb2/catalog/data/shop_vrb2_instances.yaml) that exist only in the object set shop-vrb2-instances;
      every scene of this level holds one, and its task refers to it
    object_set: shop-vrb2-instances

  - name: clutter
    number: 5
    kind: clutter
    title: more clutter
    held_out: 6-8 objects instead of 4-5, packed closer (2 cm instead of 4.5 cm between footprints), so objects partly occlude each other
    scene: {min_objects: 6, max_objects: 8, margin: 0.02}

  - name: long_horizon
    number: 6
    kind: compositions
    title: longer horizons
    held_out: >-
      two families in one instruction, a measurement then an action (the pairs listed in templates/heldout/levels.yaml),
      with one program of two parts; no other split composes families; an episode succeeds when the answer is
      within the tolerance and the action's goal holds
    # (measuring family, action family): 100 episodes of each by default; a pair needs both families generated
    compositions:
      - [measure_weight_single, stack]
      - [measure_weight_single, move_single]
      - [measure_weight_single, remove]
      - [measure_weight_multi, pick_up_weight]
      - [measure_weight_multi, stack_weight]
    frames:
      - "{first}, then {then}."
      - "{first} and then {then}."
      - "First {first}, then {then}."
      - "{first}; after that, {then}."
