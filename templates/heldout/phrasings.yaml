# Held-out phrasings: sentence frames and synonyms that the generator never uses for train/val/test.
# `shopvrb2.generators.phrasings` re-words a split's instructions with them (same scene, same program), to
# measure how a learned instruction reader generalises beyond the templated language (a "generalisation
# level"). Slots as in the family templates; [optional] parts kept with p = 0.5.
synonyms:
  name: {mug: [beaker mug], plate: [platter], bowl: [basin], object: [article], glass: [drinking glass]}
  colour: {red: [scarlet], blue: [navy], green: [emerald], white: [ivory], black: [jet-black]}
  material: {plastic: [synthetic], wooden: [timber]}
texts:
  measure_weight_single:
    - "Find out how heavy the <OBJ1> is."
    - "Tell me the weight of the <OBJ1>, please."
    - "I would like to know what the <OBJ1> weighs."
  measure_weight_multi:
    - "Find out how heavy [all] the <OBJ1> are."
    - "Tell me the weight of each of the <OBJ1>."
    - "I would like to know what [all] the <OBJ1> weigh."
  pick_up_weight:
    - "Among the <OBJ1>, lift the <WS1> one."
    - "Find the <WS1> of the <OBJ1> and pick it up."
    - "Raise the <WS1> one of [all] the <OBJ1>."
  move_single:
    - "Bring the <OBJ1> over to the <TP1> part of the table."
    - "The <OBJ1> should go to the <TP1> side of the table."
    - "Carry the <OBJ1> to the <TP1> half."
  remove:
    - "Get [all] the <OBJ1> off the <TP1> side of the table."
    - "No <OBJ1> should stay on the <TP1> part of the table."
    - "Take away the <OBJ1> from the <TP1> half [of the table]."
  move_weight:
    - "Find the <WS1> of the <OBJ1> and move it to the <TP1> part of the table."
    - "Bring the <WS1> one of [all] the <OBJ1> to the <TP1> side."
    - "The <WS1> of the <OBJ1> should go to the <TP1> half of the table."
  stack:
    - "Lay the <OBJ1> on top of the <OBJ2>."
    - "The <OBJ1> should sit on the <OBJ2>."
    - "Pile the <OBJ1> onto the <OBJ2>."
  stack_weight:
    - "Find the <WS1> of the <OBJ1> and put it on the <OBJ2>."
    - "Lay the <WS1> one of [all] the <OBJ1> on top of the <OBJ2>."
    - "The <WS1> of the <OBJ1> should sit on the <OBJ2>."
  stack_three:
    - "Pile the <OBJ1> on the <OBJ2>, and the <OBJ2> on the <OBJ3>."
    - "Make a tower with the <OBJ3> at the bottom, the <OBJ2> in the middle and the <OBJ1> on top."
    - "The <OBJ1> should sit on the <OBJ2>, which should sit on the <OBJ3>."
  stack_order:
    - "Pile [all] the <OBJ1> up so that the heaviest is at the bottom."
    - "Make a tower of [all] the <OBJ1>, lightest on top."
    - "Stack up the <OBJ1>, the heaviest one lowest."
