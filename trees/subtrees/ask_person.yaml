tree: ask_person
description: >
  Approach a person not asked yet and ask them the way (SPEC "Dialogue protocol"); when a
  street lies ahead, ask them to lead the robot across.
root:
  type: sequence
  name: AskPerson
  memory: true
  children:
    - {type: approach_pedestrian, name: Approach}
    - {type: ask_directions, name: AskDirections}
