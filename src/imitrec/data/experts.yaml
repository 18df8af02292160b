# The default expert library (SPEC section 2; paper section III-B, Eq. 9).
# Written without knowing the action.  Every rule asks that some feature of the
# candidate changes by more than sigma in a demonstration: a relation that never
# changes (a static object's pose) explains nothing, however certain it looks.
experts:
  - name: moved-object
    description: >
      The paper's example rule: when the gripper moved an object, recommend the
      templates about that object whose features change by more than sigma.
    rules:
      - templates: [gripper_and_held_relative_to_X, held_relative_to_X,
                    gripper_and_held_relative_to_X_and_Y, held_relative_to_X_and_Y,
                    gripper_and_held_relative_to_robot]
        when: [held_object, features_change]

  - name: reaching
    description: >
      When the gripper moved no object, the action is about where the gripper
      went: recommend the gripper's relations whose features change.
    rules:
      - templates: [gripper_relative_to_X, gripper_relative_to_X_and_Y, gripper_relative_to_robot]
        when: [no_held_object, features_change]

  - name: rearrangement
    description: >
      An object that moves during the demonstrations (pushed or carried) may be
      what the action is about: recommend its pose in the robot frame.
    rules:
      - templates: [object_relative_to_robot]
        when: [features_change]
