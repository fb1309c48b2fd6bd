# what is wrong: the top level is a list, not a mapping
# expect: | - | top level must be a mapping
- kind: rulebase
- name: small
