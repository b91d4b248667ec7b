family: stack
task: stack
params: {OBJ1: object, OBJ2: object}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: stackable}
  - {type: UNIQUE, target: OBJ2}
  - {type: IS, target: OBJ2, flag: stack_base}
  - {type: VALID_STACK}
program: [scene, "filter:OBJ1", scene, "filter:OBJ2", stack]
texts:
  - "Stack the <OBJ1> on [top of] the <OBJ2>."
  - "Place the <OBJ1> on [top of] the <OBJ2>."
  - "Put the <OBJ1> onto the <OBJ2>."
  - "Set the <OBJ1> down on the <OBJ2>."
