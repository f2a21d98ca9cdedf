"""The gpr-loc node graph as a whole: its nodes and their parameters (`graph`), parameters files (`params`), a
supervising launcher that starts every node in its own process (`launcher`), and a bag replayed through the
launched graph with /odometry recorded (`online`). Used by the `gpr-loc` command line and by the evaluation."""
