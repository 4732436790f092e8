# Record profile 'all': every topic of the graph, including ones that appear later (= -a).
# Used as: jimi bag record -o DIR --profile all
description: every topic of the graph
topics:
  - '*'
