"""Graded tasks of chapter 01, sprite animation: UV offsets and transforms, pixel rectangles, the controller."""

from __future__ import annotations

import numpy as np

from ...animation import keyframe_at as _keyframe_at
from ...sprites import SpriteSheet
from ..answers import Bound, Choice, Expression, Number, Vector, question
from ..task import Case, Task

__all__ = ["TASKS", "compare_keyframe"]


# Case groups (partial credit). Every group has visible cases, so that the check cell shows each kind,
# and hidden cases drawn from the grader's secret, so that no answer can be a table of known inputs.
_TOP, _BOTTOM = "top-left origin", "bottom-left origin (v up)"
_ONE_UV, _MANY_UV = "a single UV (1, 2)", "many UVs (n, 2)"
_PLAIN, _SPACED = "no margin, no spacing", "with margin and spacing"
_LOOP, _PINGPONG, _CLAMP = "loop", "pingpong", "clamp"


def _sheet_cases(rng, n, origin="bottom-left"):
    cases = []
    for _ in range(n):
        columns, rows = int(rng.integers(1, 10)), int(rng.integers(1, 8))
        index = int(rng.integers(0, columns * rows))
        cases.append((columns, rows, index, origin))
    return cases


def _uv_offset_case(columns, rows, index, origin, label):
    expected = SpriteSheet(columns, rows).uv_offset(index, origin)
    return Case((columns, rows, index), {"origin": origin}, expected, label, group=_TOP if origin == "top-left" else _BOTTOM)


def _uv_offset_random(rng, n, origin):
    return [_uv_offset_case(*c, f"random {c[0]} x {c[1]} sheet, frame {c[2]}, {c[3]}") for c in _sheet_cases(rng, n, origin)]


def _uv_offset_visible(rng):
    return [
        _uv_offset_case(4, 4, 9, "top-left", "the slides' example: 4 x 4 sheet, frame 9, top-left origin (x must be 0.25)"),
        _uv_offset_case(4, 4, 9, "bottom-left", "4 x 4 sheet, frame 9, OpenGL's bottom-left origin"),
        _uv_offset_case(3, 2, 0, "bottom-left", "frame 0 is the top-left cell: with v up its offset y is 1 - 1/rows"),
    ] + _uv_offset_random(rng, 2, "bottom-left") + _uv_offset_random(rng, 1, "top-left")


def _uv_offset_hidden(rng):
    cases = [_uv_offset_case(1, 1, 0, "bottom-left", "a single-cell sheet"),
             _uv_offset_case(7, 1, 6, "top-left", "a strip, last frame"),
             _uv_offset_case(5, 5, 24, "bottom-left", "5 x 5, last frame (bottom-right cell)")]
    c = int(rng.integers(2, 12))
    cases += [_uv_offset_case(c, 1, c - 1, "bottom-left", f"a strip of {c} frames, the last one"),
              _uv_offset_case(1, c, c - 1, "top-left", f"a column of {c} frames, the last one")]
    return cases + _uv_offset_random(rng, 6, "bottom-left") + _uv_offset_random(rng, 6, "top-left")


def _uv_transform_case(rng, columns, rows, index, label, n=None):
    n = int(rng.integers(2, 7)) if n is None else n
    uv = rng.random((n, 2))
    uv[0] = (0.0, 0.0)
    expected = SpriteSheet(columns, rows).uv_transform(uv, index)
    return Case((uv, columns, rows, index), {}, expected, label, group=_ONE_UV if n == 1 else _MANY_UV)


def _uv_transform_random(rng, n, rows_of_uv=None):
    out = []
    for c in _sheet_cases(rng, n):
        what = "one UV" if rows_of_uv == 1 else "random UVs"
        out.append(_uv_transform_case(rng, c[0], c[1], c[2], f"{what}, {c[0]} x {c[1]} sheet, frame {c[2]}", rows_of_uv))
    return out


def _uv_transform_visible(rng):
    return ([_uv_transform_case(rng, 4, 4, 9, "4 x 4 sheet, frame 9 (uv (0, 0) must land on the offset)", 1)]
            + _uv_transform_random(rng, 1, 1) + _uv_transform_random(rng, 2))


def _uv_transform_hidden(rng):
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    cases = [Case((corners, 6, 3, 13), {}, SpriteSheet(6, 3).uv_transform(corners, 13), "the plane's 4 corners", group=_MANY_UV)]
    return cases + _uv_transform_random(rng, 5, 1) + _uv_transform_random(rng, 8)


def _pixel_rect_case(columns, rows, index, cell, margin, spacing, label):
    sheet = SpriteSheet(columns, rows, cell_size=cell, margin=margin, spacing=spacing)
    group = _PLAIN if margin == 0 and spacing == 0 else _SPACED
    return Case((columns, rows, index, cell, margin, spacing), {}, sheet.pixel_rect(index), label, group=group)


def _pixel_rect_random(rng, n, spaced=True):
    out = []
    for _ in range(n):
        c, r = int(rng.integers(1, 9)), int(rng.integers(1, 6))
        cell = (int(rng.integers(8, 129)), int(rng.integers(8, 129)))
        margin, spacing = (int(rng.integers(1, 5)), int(rng.integers(1, 4))) if spaced else (0, 0)
        what = "with margin and spacing" if spaced else "packed tight"
        out.append(_pixel_rect_case(c, r, int(rng.integers(0, c * r)), cell, margin, spacing,
                                    f"random {c} x {r} sheet of {cell[0]}x{cell[1]} px cells {what}"))
    return out


def _pixel_rect_visible(rng):
    return [_pixel_rect_case(9, 5, 10, (96, 128), 0, 0, "Kenney's 9 x 5 sheet of 96 x 128 px, frame 10"),
            _pixel_rect_case(4, 2, 5, (32, 32), 2, 1, "margin 2 px, spacing 1 px, frame 5")] + _pixel_rect_random(rng, 2)


def _pixel_rect_hidden(rng):
    return _pixel_rect_random(rng, 5, spaced=False) + _pixel_rect_random(rng, 8)


def compare_keyframe(expected, actual) -> None:
    """``(current, param)``: the index must match exactly, the param to 1e-9."""
    try:
        cur, par = actual
    except Exception:
        raise AssertionError(f"expected a pair (current, param), got {actual!r}") from None
    if int(cur) != expected[0] or not float(cur).is_integer():
        raise AssertionError(f"current: expected keyframe {expected[0]}, got {cur!r}")
    if not np.isclose(float(par), expected[1], rtol=0, atol=1e-9):
        raise AssertionError(f"param: expected {expected[1]:.12g}, got {float(par):.12g}")


def _keyframe_case(durations, elapsed, mode, label):
    return Case((list(durations), elapsed, mode), {}, _keyframe_at(durations, elapsed, mode), label, compare=compare_keyframe,
                group=mode)


def _keyframe_random(rng, n, modes=("loop", "pingpong", "clamp")):
    out = []
    for i in range(n):
        k = int(rng.integers(1, 7))
        d = np.round(rng.uniform(0.05, 0.5, k), 3).tolist()
        mode = modes[i % len(modes)]
        elapsed = float(rng.uniform(-3, 3) * sum(d))
        out.append(_keyframe_case(d, elapsed, mode, f"{k} keyframes, {mode}, elapsed {elapsed:.4f} s"))
    return out


def _keyframe_visible(rng):
    d = [0.25, 0.5, 0.25]
    return [
        _keyframe_case(d, 0.375, "loop", "inside keyframe 1"),
        _keyframe_case(d, 1.125, "loop", "one loop and a bit: back in keyframe 0"),
        _keyframe_case(d, 1.125, "pingpong", "past the end, coming back: keyframe 2"),
        _keyframe_case(d, 5.0, "clamp", "clamped at the end: last keyframe, param 1"),
        _keyframe_case(d, -0.125, "loop", "negative time plays backwards: the end of the last keyframe"),
    ] + _keyframe_random(rng, 3)


def _keyframe_hidden(rng):
    d = [0.25, 0.5, 0.25]
    return [
        _keyframe_case(d, 0.25, "loop", "exactly on a boundary: the next keyframe, param 0"),
        _keyframe_case(d, 2.0, "pingpong", "a whole pingpong period: back at the start"),
        _keyframe_case(d, -0.5, "clamp", "clamped at the start"),
        _keyframe_case([0.1], 12.345, "loop", "a single keyframe"),
        _keyframe_case(d, 1000.375, "loop", "many loops at once"),
    ] + _keyframe_random(rng, 15)


TASKS = [
    Task(
        id="01.uv_offset",
        function="uv_offset",
        title="UV offset of a frame",
        points=2,
        visible=_uv_offset_visible,
        hidden=_uv_offset_hidden,
        groups=((_TOP, 1), (_BOTTOM, 1)),
        references=("coursekit.sprites.SpriteSheet",),
        hint="frames are numbered row by row from the top-left cell; the two origins differ only in o_y (lesson, sections 1 and 2)",
    ),
    Task(
        id="01.uv_transform",
        function="uv_transform",
        title="The vertex shader's UV transform",
        points=2,
        visible=_uv_transform_visible,
        hidden=_uv_transform_hidden,
        groups=((_ONE_UV, 1), (_MANY_UV, 1)),
        references=("coursekit.sprites.SpriteSheet",),
        hint="every row of uv moves into the frame's cell, with v up as in OpenGL: uv (0, 0) lands on the cell's bottom-left corner (lesson, section 3)",
    ),
    Task(
        id="01.pixel_rect",
        function="pixel_rect",
        title="A cell's pixel rectangle with margins and spacing",
        points=1,
        visible=_pixel_rect_visible,
        hidden=_pixel_rect_hidden,
        groups=((_PLAIN, 0.5), (_SPACED, 0.5)),
        references=("coursekit.sprites.SpriteSheet",),
        hint="the margin comes once before the first cell, the spacing once between two cells; y goes down from the image's top (lesson, section 4)",
    ),
    Task(
        id="01.keyframe_at",
        function="keyframe_at",
        title="Where a keyframe controller is after playing some time",
        points=3,
        visible=_keyframe_visible,
        hidden=_keyframe_hidden,
        groups=((_LOOP, 1), (_PINGPONG, 1), (_CLAMP, 1)),
        references=("coursekit.animation.keyframe_at", "coursekit.animation.KeyframeController"),
        hint="reduce the time to the playhead's position first (each mode its own way), then find the keyframe holding it; "
             "a boundary belongs to the next keyframe, the very end to the last one with param 1 (lesson, section 5)",
    ),
]


# --------------------------------------------------------------------------- debug, predict, self-check
# (issue 14). The answers are computed here with coursekit's reference, never typed in: a wrong
# reference would fail tests/test_grading_kinds.py against the solution notebook's own answers.

_DEBUG_SYMPTOM = ("the frames come out upside down: frame 0 shows the bottom row of the sheet and the last row shows the "
                  "top, while one-row sheets look right; compare with the lesson, section 2 (which way v points)")


def _frame_rect_expected(columns, rows, index):
    sheet = SpriteSheet(columns, rows)
    ox, oy = sheet.uv_offset(index, "bottom-left")
    return np.array([ox, oy, ox + 1.0 / columns, oy + 1.0 / rows])


def _frame_rect_case(columns, rows, index, label):
    return Case((columns, rows, index), {}, _frame_rect_expected(columns, rows, index), label)


def _frame_rect_visible(rng):
    return [_frame_rect_case(4, 4, 0, "4 x 4 sheet, frame 0: the top-left cell"),
            _frame_rect_case(9, 1, 4, "a one-row strip"),
            _frame_rect_case(3, 4, 11, "3 x 4 sheet, the last frame")] + [
        _frame_rect_case(c, r, i, f"random {c} x {r} sheet, frame {i}") for c, r, i, _ in _sheet_cases(rng, 2)]


def _frame_rect_hidden(rng):
    return [_frame_rect_case(c, r, i, f"random {c} x {r} sheet, frame {i}") for c, r, i, _ in _sheet_cases(rng, 10)
            if r > 1 or rng.random() < 0.2] + [_frame_rect_case(2, int(rng.integers(2, 9)), 0, "frame 0 of a tall sheet")]


def _pingpong_question():
    durations, t = [0.2, 0.2, 0.2, 0.2], 1.1
    return int(_keyframe_at(durations, t, "pingpong")[0])


def _oy_case(r, R, label):
    return Case((), {}, Bound({"r": float(r), "R": float(R)}, float(SpriteSheet(1, R).uv_offset(r, "bottom-left")[1])), label)


def _oy_visible(rng):
    return [_oy_case(2, 4, "row 2 of a 4-row sheet"), _oy_case(0, 3, "row 0 (the top row) of a 3-row sheet")]


def _oy_hidden(rng):
    out = []
    for _ in range(8):
        R = int(rng.integers(2, 40))
        out.append(_oy_case(int(rng.integers(0, R)), R, "a row of a random sheet"))
    return out


def _frame13():
    sheet = SpriteSheet(6, 3)
    scale = sheet.uv_transform(np.ones((1, 2)), 13)[0] - sheet.uv_transform(np.zeros((1, 2)), 13)[0]
    return np.array([scale, sheet.uv_offset(13, "top-left"), sheet.uv_offset(13, "bottom-left")])


def _pingpong_choice(options):
    d, t = [0.25] * 3, 0.9  # 0.6 s on the way back: inside a keyframe, on no boundary
    now, later = _keyframe_at(d, t, "pingpong"), _keyframe_at(d, t + 1e-3, "pingpong")
    where = f"keyframe {now[0]}, moving {'backwards' if later < now else 'forwards'}"
    return next(k for k, v in options.items() if v == where)


_PINGPONG_OPTIONS = Choice({"a": "keyframe 2, moving forwards", "b": "keyframe 2, moving backwards",
                            "c": "keyframe 0, moving forwards", "d": "keyframe 1, moving backwards"})


def _answer_tasks():
    return [
        question("01.predict_pingpong", "Predict: which keyframe a pingpong controller shows", Number(atol=0),
                 _pingpong_question(), points=1, difficulty=2, minutes=5, label="the keyframe at t = 1.1 s",
                 explanation="T = 4 x 0.2 = 0.8 s; pingpong reflects the time: p = 1.1 mod 1.6 = 1.1 s, past T, so the playhead "
                             "is at T - (p - T) = 0.5 s, moving backwards, inside keyframe 2 ([0.4, 0.6) s). Lesson, section 5."),
        Task(id="01.predict_oy", function="", kind="answer", points=1, difficulty=2, minutes=8,
             title="Predict: o_y of row r of an R-row sheet flipped on load (v up)",
             answer=Expression(("r", "R")), visible=_oy_visible, hidden=_oy_hidden,
             explanation="Flipped on load, the image's top row is uploaded last, so with v up row 0 (the top of the image) is at "
                         "the top of UV space: its cell starts at v = 1 - 1/R, and row r starts at 1 - (r + 1)/R. On an image "
                         "uploaded as stored (no flip, v = 0 at the top row) the slides' r/R applies instead. Lesson, section 2."),
        question("01.self_frame13", "Check yourself 1: scale and offsets of frame 13 on a 6 x 3 sheet", Vector((3, 2)),
                 _frame13(), label="rows: scale, top-left offset, bottom-left offset",
                 explanation="Column 13 mod 6 = 1, row 13 // 6 = 2. Scale (1/6, 1/3); top-left offset (1/6, 2/3); bottom-left "
                             "offset (1/6, 1 - 3/3) = (1/6, 0): the bottom row."),
        question("01.self_reversed_rows", "Check yourself 2: right column, rows in reverse order",
                 Choice({"a": "the columns and rows were swapped in index % columns, index // columns",
                         "b": "the offsets assume one upload (flipped on load or not) and the texture got the other",
                         "c": "the scale should be (1/rows, 1/columns)"}), "b", minutes=2,
                 explanation="The offsets assume one upload and the texture got the other: the slides' o_y = row/r on an image "
                             "flipped on load, or 1 - (row + 1)/r on an image uploaded as stored."),
        question("01.self_fractional_cell", "Check yourself 3: a cell of 204.8 px",
                 Choice({"a": "offsets are fractions of the texture either way; sampling works in whole pixels and must not "
                              "read across a cell's edge",
                         "b": "UV offsets must be rounded to whole pixels first",
                         "c": "neither needs a special case"}), "a", difficulty=2,
                 explanation="An offset is column / columns either way. A pixel is whole: each belongs to the cell containing its "
                             "centre, and a filter must not read across the edge, or the neighbouring frame bleeds in."),
        question("01.self_pingpong", "Check yourself 4: 3 pingpong keyframes of 0.25 s after 0.9 s", _PINGPONG_OPTIONS,
                 _pingpong_choice(_PINGPONG_OPTIONS.options), difficulty=2,
                 explanation="T = 0.75 s; 0.9 s is 0.15 s into the way back, position 0.75 - 0.15 = 0.6 s: inside keyframe 2 "
                             "([0.5, 0.75) s) at param 0.4, moving backwards."),
        question("01.self_ticks", "Check yourself 5: why integer ticks",
                 Choice({"a": "integers are faster to add than floats",
                         "b": "frame-sized steps are exact in ticks, so a million small updates land where one big one does",
                         "c": "numpy cannot take the modulo of a float"}), "b", difficulty=2,
                 explanation="Integer ticks make every frame-sized step exact, so a million updates or one big one land on the same "
                             "tick; float seconds drift by rounding at every addition."),
    ]


TASKS += [
    Task(
        id="01.frame_uv_rect",
        function="frame_uv_rect",
        kind="debug",
        title="Debug: a frame's UV rectangle (v up)",
        points=2,
        difficulty=2,
        minutes=10,
        visible=_frame_rect_visible,
        hidden=_frame_rect_hidden,
        references=("coursekit.sprites.SpriteSheet",),
        hint=_DEBUG_SYMPTOM,
    ),
    *_answer_tasks(),
]

for _task, (_difficulty, _minutes) in zip(TASKS[:4], [(1, 10), (1, 8), (2, 10), (3, 20)]):
    _task.difficulty, _task.minutes = _difficulty, _minutes
