from agents.planning import BUSY, IDLE, MOVES, URGENT, Planner, SeatState
from overcooked.enums import Action
from overcooked.layouts import parse_layout


def walk(rows, goals, ranks, steps):
    """Play the planner's team plans on `rows` (moves only; a move into a non-floor cell just turns).

    Asserts that no two seats ever share a cell or swap cells. Returns each seat's cells, step by step,
    and the first step at which each seat interacts (None if it never does).
    """
    layout = parse_layout(rows, name="planner_test")
    planner = Planner(layout)
    pos = [(int(x), int(y)) for x, y in layout.start_pos]
    orient = [int(Action.NORTH)] * len(pos)
    came_from = [planner.cell(p) for p in pos]
    trail, reached = [list(pos)], [None] * len(pos)
    for step in range(steps):
        seats = [SeatState(pos[s], orient[s], came_from[s], goals[s], ranks[s]) for s in range(len(pos))]
        actions = planner.plan_team(seats)
        came_from = [planner.cell(p) for p in pos]
        after = list(pos)
        for s, action in actions.items():
            if action == Action.INTERACT:
                dx, dy = [(0, -1), (0, 1), (1, 0), (-1, 0)][orient[s]]
                assert (pos[s][0] + dx, pos[s][1] + dy) in goals[s]
                reached[s] = step if reached[s] is None else reached[s]
            elif action in MOVES:
                orient[s] = int(action)
                x, y = pos[s][0] + MOVES[action][0], pos[s][1] + MOVES[action][1]
                if planner.cell((x, y)) in planner.adj:
                    after[s] = (x, y)
        assert len(set(after)) == len(after), f"collision at step {step}: {after}"
        for a in range(len(pos)):
            for b in range(len(pos)):
                assert a == b or (after[a], after[b]) != (pos[b], pos[a]), f"swap at step {step}"
        pos = after
        trail.append(list(pos))
    return trail, reached


def test_seats_facing_each_other_in_a_one_wide_ring_pass_and_reach_their_goals():
    rows = [
        "XXXXXXX",
        "S1   2O",  # seat 1 wants the onion dispenser behind seat 2, and seat 2 the serving tile behind seat 1
        "X XXX X",
        "X     X",
        "XXXPDXX",
    ]
    _, reached = walk(rows, goals=[{(6, 1)}, {(0, 1)}], ranks=[BUSY, BUSY], steps=20)
    assert None not in reached


def test_a_path_avoids_the_cell_a_higher_seat_keeps():
    rows = [
        "XXXXXXX",
        "X2 1  S",
        "X     X",
        "XXOPDXX",
    ]
    # Seat 1 works at the counter above it the whole time; seat 2 must go around it to the serving tile.
    trail, reached = walk(rows, goals=[{(3, 0)}, {(6, 1)}], ranks=[URGENT, BUSY], steps=10)
    assert all(cells[0] == (3, 1) for cells in trail)
    assert all(cells[1] != (3, 1) for cells in trail)
    assert reached[0] == 0 and reached[1] is not None and reached[1] <= 7  # the detour is 6 steps


def test_an_idle_seat_steps_into_a_nook_to_let_a_busy_seat_through():
    rows = [
        "XXXXDXXX",
        "O1  2  S",
        "XXX XXXX",
        "XXXPXXXX",
    ]
    trail, reached = walk(rows, goals=[{(7, 1)}, set()], ranks=[URGENT, IDLE], steps=12)
    assert reached[0] is not None
    assert (3, 2) in [cells[1] for cells in trail]  # the only cell off the corridor
