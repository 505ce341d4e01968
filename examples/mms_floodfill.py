"""A floodfill to the centre, written for mms (mackorone/mms): run it on the physical mouse.

    python -m mousesim mms --maze ../shared/mazes/classic/AAMC15Maze.txt \
        -- python3 examples/mms_floodfill.py

One cell per ``moveForward``, as most mms programs go: read the walls, set them in
the simulator's map (``setWall``), flood the cell distances to the centre with
unknown walls taken as open, step to the neighbour downhill (straight on when
it ties), colour the cells visited. It stops in the centre. A ``crash`` (a wall
the mouse found where it believed none) is a wall: it floods again.
"""

import sys
from collections import deque

DIRECTIONS = "nesw"
STEPS = ((0, 1), (1, 0), (0, -1), (-1, 0))


def ask(command: str) -> str:
    print(command, flush=True)
    return sys.stdin.readline().strip()


def tell(command: str) -> None:
    print(command, flush=True)


def main() -> None:
    width, height = int(ask("mazeWidth")), int(ask("mazeHeight"))
    xs = {(width - 1) // 2, width // 2}
    ys = {(height - 1) // 2, height // 2}
    goals = {(x, y) for x in xs for y in ys}
    walls: set[tuple[int, int, int]] = set()

    def set_wall(x: int, y: int, d: int) -> None:
        walls.add((x, y, d))
        nx, ny = x + STEPS[d][0], y + STEPS[d][1]
        walls.add((nx, ny, (d + 2) % 4))
        tell(f"setWall {x} {y} {DIRECTIONS[d]}")

    def open_(x: int, y: int, d: int) -> bool:
        nx, ny = x + STEPS[d][0], y + STEPS[d][1]
        return 0 <= nx < width and 0 <= ny < height and (x, y, d) not in walls

    def flood() -> dict[tuple[int, int], int]:
        dist = {g: 0 for g in goals}
        queue = deque(goals)
        while queue:
            x, y = queue.popleft()
            for d in range(4):
                n = (x + STEPS[d][0], y + STEPS[d][1])
                if open_(x, y, d) and n not in dist:
                    dist[n] = dist[(x, y)] + 1
                    queue.append(n)
        return dist

    x, y, heading = 0, 0, 0
    while (x, y) not in goals:
        for query, turn in (("wallFront", 0), ("wallRight", 1), ("wallLeft", 3)):
            if ask(query) == "true":
                set_wall(x, y, (heading + turn) % 4)
        tell(f"setColor {x} {y} G")
        dist = flood()
        if (x, y) not in dist:
            print("no way to the centre", file=sys.stderr)
            return
        choices = [(heading + turn) % 4 for turn in (0, 1, 3, 2)]
        best = min((d for d in choices if open_(x, y, d)),
                   key=lambda d: dist.get((x + STEPS[d][0], y + STEPS[d][1]), 1 << 20))
        turn = (best - heading) % 4
        for command in {1: ["turnRight"], 2: ["turnRight", "turnRight"], 3: ["turnLeft"]}.get(
                turn, []):
            ask(command)
        heading = best
        if ask("moveForward") == "crash":
            set_wall(x, y, heading)
            continue
        x, y = x + STEPS[heading][0], y + STEPS[heading][1]
        tell(f"setText {x} {y} {dist.get((x, y), '?')}")
    print(f"reached the centre at ({x}, {y})", file=sys.stderr)


if __name__ == "__main__":
    main()
