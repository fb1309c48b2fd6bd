# what is wrong: an unquoted date that does not exist (YAML reads 2020-02-30 as a timestamp)
# expect:  | 4 | cannot read '2020-02-30': day is out of range for month
kind: rulebase
name: 2020-02-30
