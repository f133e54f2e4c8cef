"""The campaign's progress bar on stderr (tqdm): runs done of the total, successes so far in the
postfix, the elapsed time and the time left (tqdm extrapolates this session's pace; a resumed
campaign starts at the runs already done).

On a terminal the bar is redrawn in place; otherwise (a log file, a pipe) it is written about every
twentieth of the campaign.
"""

from __future__ import annotations

import sys

from tqdm import tqdm


class Progress:
    def __init__(self, total: int, done: int, successes: int, stream=None):
        self.successes = successes
        stream = stream or sys.stderr
        tty = getattr(stream, "isatty", lambda: False)()
        self.bar = tqdm(total=total, initial=done, file=stream, unit="run", desc="campaign", ascii=not tty,
                        dynamic_ncols=tty, mininterval=0.2 if tty else 0.0, miniters=1 if tty else max(1, total // 20))
        self._postfix()

    def _postfix(self, n: int | None = None) -> None:
        n = self.bar.n if n is None else n
        self.bar.set_postfix_str(f"{self.successes} ok ({100 * self.successes / n:.1f}%)" if n else "0 ok",
                                 refresh=False)

    def update(self, success: bool) -> None:
        self.successes += int(success)
        self._postfix(self.bar.n + 1)  # the run this update counts
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
