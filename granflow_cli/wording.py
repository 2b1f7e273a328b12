"""Wording shared by messages of every layer (config, plan, files, commands).

Nothing here imports the rest of the package, so the physics-free layers (sweep, io) and
the commands (cli) all say counts the same way.
"""


def plural(n, word, words=None):
    """``"1 value"``, ``"3 values"``; ``words`` for an irregular plural."""
    return f"{n} {word if n == 1 else (words or word + 's')}"
