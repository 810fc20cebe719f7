# Every node kind: composites with memory, parallel policies, decorators, a guard,
# two instances of one subtree with overrides, remaps between behaviours.
tree: mission
params: {retries: 2}
root:
  type: selector
  name: Mission
  memory: false
  children:
    - {type: error_is, name: Failed, params: {codes: [no_path, stuck]}}
    - type: sequence
      name: Work
      memory: true
      children:
        - {type: produce, name: Make, params: {value: 7}, remap: {out: "{/made}"}}
        - {type: consume, name: Use, params: {expect: 7}, remap: {inp: "{/made}"}}
        - {type: subtree, file: subtrees/pair.yaml, name: first, params: {v: 5}}
        - type: subtree
          file: subtrees/pair.yaml
          name: second
          remap: {out: "{/second_out}"}
        - type: parallel
          name: Both
          policy: success_on_all
          children:
            - {type: succeed}
            - type: retry
              params: {num_failures: "$retries"}
              child: {type: check_blackboard, params: {key: /made, op: "==", value: 7}}
        - type: eternal_guard
          name: Guarded
          condition: {type: check_blackboard, name: Allowed, params: {key: /made, op: exists}}
          child:
            type: timeout
            params: {duration: 10}
            child: {type: wait, params: {seconds: 1.0}}
        - {type: inverter, child: {type: fail}}
