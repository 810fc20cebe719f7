# Every plain decorator once, under a parallel that lets each run.
tree: decorators
root:
  type: parallel
  name: All
  policy: success_on_one
  children:
    - {type: retry, params: {num_failures: 2}, child: {type: script, name: S1, params: {statuses: [failure, success]}}}
    - {type: repeat, params: {num_success: 2}, child: {type: script, name: S2}}
    - {type: one_shot, params: {policy: on_successful_completion}, child: {type: script, name: S3, params: {statuses: [failure, success]}}}
    - {type: inverter, child: {type: script, name: S4}}
    - {type: pass_through, child: {type: script, name: S5, params: {statuses: [running, success]}}}
    - {type: count, child: {type: script, name: S6}}
    - {type: success_is_failure, child: {type: script, name: S7}}
    - {type: failure_is_success, child: {type: script, name: S8, params: {statuses: [failure]}}}
    - {type: running_is_failure, child: {type: script, name: S9, params: {statuses: [running]}}}
    - {type: running_is_success, child: {type: script, name: S10, params: {statuses: [running]}}}
    - {type: failure_is_running, child: {type: script, name: S11, params: {statuses: [failure]}}}
    - {type: success_is_running, child: {type: script, name: S12}}
    - type: sequence
      name: Waiting
      memory: true
      children:
        - {type: wait, params: {seconds: 0.5}}
        - type: selector
          memory: false
          children:
            - {type: error_is, params: {codes: [dead_end]}}
            - {type: succeed}
