This is not a study.
It is: prose, with a colon: and more: colons
  - and a stray list
