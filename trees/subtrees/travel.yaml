tree: travel
description: >
  Follow the known route: at an intersection where a street must be crossed first, ask a
  person (who is asked to lead across); otherwise drive the next action along the sidewalk.
params:
  lookahead: 4.0
root:
  type: sequence
  name: Travel
  memory: false
  children:
    - {type: route_known, name: RouteKnown}
    - type: selector
      name: CrossOrFollow
      memory: false
      children:
        - type: sequence
          name: NeedALeader
          memory: false
          children:
            - {type: at_intersection, name: AtIntersection}
            - {type: street_crossing_ahead, name: StreetCrossingAhead}
            - {type: subtree, name: leader, file: ask_person.yaml}
        - {type: follow_sidewalk, name: FollowSidewalk, params: {lookahead: "$lookahead"}}
