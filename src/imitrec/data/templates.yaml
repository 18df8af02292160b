# The default template library (SPEC section 2; paper section III-B and V).
# Roles: gripper (each end effector), held (the object the gripper holds throughout
# the demonstrations, detected), robot (the robot reference frame), and free roles
# X, Y bound to every object present.  `frames`: where the reproduction is expressed.
templates:
  - name: gripper_relative_to_X
    description: the gripper's pose relative to an object (reaching for X; paper T2)
    features: ["rel_{x,y,z,yaw}(gripper|X)"]
    frames: [X]

  - name: gripper_and_held_relative_to_X
    description: the gripper and the object it holds relative to a target object (paper T0)
    features: ["rel_{x,y,z,yaw}(gripper|X)", "rel_{x,y,z,yaw}(held|X)"]
    frames: [X]

  - name: held_relative_to_X
    description: the held object relative to a target object
    features: ["rel_{x,y,z,yaw}(held|X)"]
    frames: [X]

  - name: gripper_relative_to_X_and_Y
    description: the gripper relative to two objects
    features: ["rel_{x,y,z,yaw}(gripper|X)", "rel_{x,y,z,yaw}(gripper|Y)"]
    frames: [X, Y]

  - name: gripper_and_held_relative_to_X_and_Y
    description: the gripper and the held object relative to two objects
    features: ["rel_{x,y,z,yaw}(gripper|X)", "rel_{x,y,z,yaw}(held|X)",
               "rel_{x,y,z,yaw}(gripper|Y)", "rel_{x,y,z,yaw}(held|Y)"]
    frames: [X, Y]

  - name: held_relative_to_X_and_Y
    description: the held object relative to two objects (paper, table setting)
    features: ["rel_{x,y,z,yaw}(held|X)", "rel_{x,y,z,yaw}(held|Y)"]
    frames: [X, Y]

  - name: gripper_relative_to_robot
    description: the gripper's pose in the robot frame (paper T3/T4)
    features: ["pos_{x,y,z,yaw}(gripper)"]
    frames: [robot]

  - name: gripper_and_held_relative_to_robot
    description: the gripper and the held object in the robot frame
    features: ["pos_{x,y,z,yaw}(gripper)", "pos_{x,y,z,yaw}(held)"]
    frames: [robot]

  - name: object_relative_to_robot
    description: an object's pose in the robot frame, the gripper replayed in the robot frame (paper T1)
    features: ["pos_{x,y,z,yaw}(X)"]
    frames: [robot]
