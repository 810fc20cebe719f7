tree: ace_mission
description: >
  The ACE mission (SPEC "The mission tree", ALGORITHMS §5 and §6): reach the named goal place
  in a city the robot has never seen, by asking pedestrians. Each tick update_route keeps the
  route graph (/route) and the mission's memory (/mission/state); then a priority selector,
  re-evaluated every tick, picks the most relevant branch: the safety guard, goal completion, the recoveries of
  the mission's error codes (/mission/error), a crossing led by a person, driving to the goal
  place once recognised, following the route along the sidewalk (asking someone to lead at an
  intersection where a street must be crossed), asking a pedestrian for directions, and, with
  nobody in sight, exploring.
params:
  speed_lookahead: 4.0
root:
  type: sequence
  name: Mission
  memory: false
  children:
    - {type: update_route, name: UpdateRoute}
    - type: selector
      name: Priorities
      memory: false
      children:
        # safety first (SPEC): holds the robot while a person or an occupied cell lies in its
        # swept footprint (the person engaged with excepted), at most 8 s; then
        # /mission/error = stuck, and the recoveries' Unstick backs off
        - {type: safety_guard, name: SafetyGuard}
        - {type: goal_reached, name: GoalReached, params: {radius: 1.5}}
        - type: success_is_running
          name: KeepGoing
          child:
            type: selector
            name: Work
            memory: false
            children:
              - {type: subtree, name: recoveries, file: subtrees/recoveries.yaml}
              - type: sequence
                name: Crossing
                memory: false
                children:
                  - {type: person_leading, name: PersonLeading}
                  - {type: follow_person_across_street, name: FollowLeader, params: {distance: 1.6}}
              - type: sequence
                name: ToThePlace
                memory: false
                children:
                  - {type: place_seen, name: PlaceSeen}
                  - {type: go_to_place, name: GoToPlace}
              - {type: subtree, name: travel, file: subtrees/travel.yaml, params: {lookahead: "$speed_lookahead"}}
              - {type: subtree, name: ask, file: subtrees/ask_person.yaml}
              - {type: explore, name: Explore}
              # an error was just raised: its recovery runs on the next tick
              - {type: running, name: RecoverNextTick}
