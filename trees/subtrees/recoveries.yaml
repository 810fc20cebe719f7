tree: recoveries
description: >
  The recoveries of the mission's own error codes (SPEC "Error codes", /mission/error), each a
  guarded sequence: "are you sure?" on route_conflict; on a dead end the connection is deleted
  and another person asked; a person who refused, did not know, walked away or ignored the
  robot is not asked again (another person is); route_exhausted asks again; a leader lost on
  the carriageway sends the robot back to the sidewalk to ask again; nobody in sight: explore;
  stuck (the safety guard held the robot 8 s, or there was no direction to set off in): back
  off from what is in the way, and the branch that was running plans again.
root:
  type: selector
  name: Recover
  memory: false
  children:
    - type: sequence
      name: Unstick
      memory: false
      children:
        - {type: error_is, name: IsStuck, params: {codes: [stuck]}, remap: {error: "{/mission/error}"}}
        - {type: back_off, name: BackOff}
    - type: sequence
      name: AreYouSure
      memory: false
      children:
        - {type: error_is, name: IsRouteConflict, params: {codes: [route_conflict]}, remap: {error: "{/mission/error}"}}
        - {type: confirm_answer, name: ConfirmAnswer}
    - type: sequence
      name: DeadEnd
      memory: false
      children:
        - {type: error_is, name: IsDeadEnd, params: {codes: [dead_end]}, remap: {error: "{/mission/error}"}}
        - {type: delete_connection, name: DeleteConnection}
    - type: sequence
      name: AnotherPerson
      memory: false
      children:
        - type: error_is
          name: IsPersonFailure
          params: {codes: [person_refused, person_dont_know, person_walked_away, person_ignored]}
          remap: {error: "{/mission/error}"}
        - {type: next_person, name: NextPerson}
    - type: sequence
      name: AskAgain
      memory: false
      children:
        - {type: error_is, name: IsRouteExhausted, params: {codes: [route_exhausted]}, remap: {error: "{/mission/error}"}}
        - {type: next_person, name: ForgetAndAsk}
    - type: sequence
      name: LostLeader
      memory: false
      children:
        - {type: error_is, name: IsLostPerson, params: {codes: [lost_person]}, remap: {error: "{/mission/error}"}}
        - {type: return_to_sidewalk, name: ReturnToSidewalk}
    - type: sequence
      name: NobodyInSight
      memory: false
      children:
        - {type: error_is, name: IsNoPersonFound, params: {codes: [no_person_found]}, remap: {error: "{/mission/error}"}}
        - {type: explore, name: SearchPeople}
