# what is wrong: an explicit YAML document marker with nothing in it
# expect: | - | file is empty
---
...
