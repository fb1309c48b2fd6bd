# what is wrong: an anchor whose list contains an alias to itself (a cycle)
# expect:  | 5 | alias *loop refers to a node that contains it
kind: rulebase
name: cycle
inputs: &loop [1, *loop]
