# what is wrong: the file holds only comments, no YAML document
# expect: | - | file is empty
# kind: rulebase
#   name: small
