# imitrec reproduce DEMOS SCENE --experts examples/experts/near_the_robot.yaml --explain
# Adds a template and an expert to the defaults; "my_rules.py:only_near_the_robot" is the
# function in my_rules.py beside this file (named by its file: runs its code).
templates:
  - name: held_beside_X_facing_Y
    description: the held object relative to X, its distance to Y
    features: ["rel_{x,y,yaw}(held|X)", "dist(held|Y)"]
    frames: [X]
experts:
  - name: my-lab
    description: placing next to things within reach
    rules:
      - templates: [held_beside_X_facing_Y]
        when: [held_object, {features_change: {sigma_length: 0.05, sigma_angle: 20}}]
      - templates: "*"
        when: ["my_rules.py:only_near_the_robot"]
