# CLIER's own paraphrase frames: training-data augmentation for the program generator (a user's choice, not
# the benchmark's language). `shopvrb2 train clier --module program` adds, per train scene, one re-wording of
# its task with one of these frames (`baselines/clier/data.py: paraphrased_pairs`, the same slot filling as
# the held-out phrasings). Written to widen the reader's frames, with a rule that keeps the held-out
# measure fair (tests/baselines/test_clier.py): no frame here is a held-out frame
# (templates/heldout/phrasings.yaml), and no word here is one that only the held-out frames use (their new
# verbs and phrases: "pile", "lay", "sit", "bring", "carry", "find", "stay", "tower", "bottom" of a
# stack_three, ...). No synonyms: the held-out synonyms stay unseen.
synonyms: {}
# Joins for CLIER's composed training instructions (`data.py: composed_pairs`): a measuring task worded as an
# order, then an action task, as one instruction whose program is the two in sequence. Plain English joins
# of CLIER's own; with punctuation dropped by the tokeniser the first reads like level 6's first frame
# (templates/heldout/levels.yaml), and the other three of level 6's frames ("and then", "First ..., then",
# "; after that,") are never seen in training.
compositions:
  - "{first}, then {then}."
  - "{first}, and afterwards {then}."
  - "{first}. Next, {then}."
  - "{first} before you {then}."
texts:
  measure_weight_single:
    - "Check the weight of the <OBJ1>."
    - "Could you weigh the <OBJ1>?"
    - "Determine the weight of the <OBJ1>."
    - "What does the <OBJ1> weigh?"
    - "Pick up the <OBJ1> and read its weight."
    - "Report the weight of the <OBJ1> [to me]."
  measure_weight_multi:
    - "Check how much [all] the <OBJ1> weigh."
    - "Could you weigh [all] the <OBJ1>?"
    - "Determine the weight of every one of the <OBJ1>."
    - "What do [all] the <OBJ1> weigh?"
    - "Report the weights of [all] the <OBJ1>."
    - "Pick up each of the <OBJ1> and read its weight."
  pick_up_weight:
    - "Hold up the <WS1> one of the <OBJ1>."
    - "Grasp the <WS1> of the <OBJ1> and hold it."
    - "Weigh the <OBJ1> and pick up the <WS1> one."
    - "Lift up whichever of the <OBJ1> is <WS1>."
    - "Pick up the <WS1> one from [all] the <OBJ1>."
    - "Take the <WS1> of [all] the <OBJ1> into the gripper."
  move_single:
    - "Shift the <OBJ1> to the <TP1> part of the table."
    - "Transfer the <OBJ1> to the <TP1> side."
    - "Relocate the <OBJ1> onto the <TP1> half of the table."
    - "Pick up the <OBJ1> and put it down on the <TP1> side [of the table]."
    - "Reposition the <OBJ1> on the <TP1> side of the table."
    - "Put the <OBJ1> over on the <TP1>."
  remove:
    - "Move [all] the <OBJ1> off the <TP1> part of the table."
    - "Ensure the <TP1> side [of the table] has none of the <OBJ1>."
    - "Empty the <TP1> half of the table of [all] <OBJ1>."
    - "Shift every one of the <OBJ1> off the <TP1> side of the table."
    - "The <TP1> part of the table must be free of <OBJ1>."
    - "Clear [all] the <OBJ1> from the <TP1> side."
  move_weight:
    - "Shift the <WS1> of [all] the <OBJ1> to the <TP1> side of the table."
    - "Transfer the <WS1> one of the <OBJ1> to the <TP1> half."
    - "Weigh the <OBJ1> and move the <WS1> one to the <TP1> part of the table."
    - "Take the <WS1> of the <OBJ1> over to the <TP1> side."
    - "Relocate whichever of the <OBJ1> is <WS1> to the <TP1> half of the table."
  stack:
    - "Rest the <OBJ1> on the <OBJ2>."
    - "Pick up the <OBJ1> and put it on the <OBJ2>."
    - "Set the <OBJ1> on top of the <OBJ2>."
    - "Place the <OBJ1> standing on the <OBJ2>."
    - "Move the <OBJ1> onto the <OBJ2>."
    - "Onto the <OBJ2>, place the <OBJ1>."
  stack_weight:
    - "Rest the <WS1> of [all] the <OBJ1> on the <OBJ2>."
    - "Weigh the <OBJ1> and put the <WS1> one on the <OBJ2>."
    - "Move the <WS1> one of the <OBJ1> onto the <OBJ2>."
    - "Onto the <OBJ2>, place the <WS1> of the <OBJ1>."
    - "Set whichever of the <OBJ1> is <WS1> on top of the <OBJ2>."
  stack_three:
    - "Put the <OBJ2> on the <OBJ3>, then the <OBJ1> on the <OBJ2>."
    - "Start with the <OBJ3>, put the <OBJ2> on it and the <OBJ1> on top."
    - "Rest the <OBJ1> on the <OBJ2> and the <OBJ2> on the <OBJ3>."
    - "Form a stack of three: the <OBJ3> first, then the <OBJ2>, then the <OBJ1>."
    - "Onto the <OBJ3> put the <OBJ2>, and onto the <OBJ2> put the <OBJ1>."
    - "Set the <OBJ1> on top, the <OBJ2> below it and the <OBJ3> under both."
  stack_order:
    - "Build a stack from [all] the <OBJ1>, heaviest first."
    - "Weigh [all] the <OBJ1> and stack them, heaviest at the bottom."
    - "Put the <OBJ1> on top of each other, the heaviest at the bottom."
    - "Order [all] the <OBJ1> by weight in a stack, the heaviest underneath."
    - "Stack [all] the <OBJ1> with each one lighter than the one under it."
