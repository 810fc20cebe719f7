tree: course
description: >
  Drive the world's course (`ace-bt run --course`): the course reaches the robot on /course in
  the map frame, as an instruction; follow_course hands navigation one waypoint at a time and
  sets /done = goal_reached within 0.5 m of the last one. Beside it, person_guard holds the
  robot still (/stop) while a tracked person is within stopping distance ahead, and excuse_me
  (after follow_course: it overlays its own goal while it acts) says "excuse me" to a person
  standing in the way on a narrow sidewalk, waits for them to step aside, then passes them.
root:
  type: parallel
  name: Course
  policy: success_on_one
  children:
    - {type: person_guard, name: PersonGuard, params: {distance: 1.8, fov_deg: 50.0}}
    - {type: follow_course, name: FollowCourse, params: {lookahead: 3.0, tolerance: 0.5}}
    - {type: excuse_me, name: ExcuseMe}
