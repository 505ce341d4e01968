"""A left-wall follower for mms, for the tests: a fixed number of moves, then it exits."""

import sys

MOVES = int(sys.argv[1]) if len(sys.argv) > 1 else 40


def ask(command):
    print(command, flush=True)
    return sys.stdin.readline().strip()


for _ in range(MOVES):
    if ask("wallLeft") == "false":
        ask("turnLeft")
    while ask("wallFront") == "true":
        ask("turnRight")
    if ask("moveForward") == "crash":
        print("crashed", file=sys.stderr)
