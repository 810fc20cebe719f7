tree: course
description: >
  Drive the world's course (`ace-bt run --course`): the course reaches the robot on /course in
  the map frame, as an instruction; follow_course hands navigation one waypoint at a time and
  sets /done = goal_reached within 0.5 m of the last one.
root:
  type: follow_course
  name: FollowCourse
  params: {lookahead: 3.0, tolerance: 0.5}
