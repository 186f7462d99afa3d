"""The same package name as tests/fmus/demolib_v1, another version: a counter."""
VERSION = 2


class Counter:
    def __init__(self, increment: int):
        self.count = 0
        self.increment = increment

    def step(self) -> None:
        self.count += self.increment
