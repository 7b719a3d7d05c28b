"""Write a scalar signal to a CSV file in the run folder."""

from __future__ import annotations

from ultrafine.runtime.block import Block, Input, on
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import Param


class CsvWriter(Block):
    """One line ``t_us,value`` per message, in ``<run folder>/<filename>``; flushed at stop."""

    inp = Input(Scalar, doc="signal to write")
    filename = Param("signal.csv", doc="file name inside the run folder")

    def start(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._file = open(self.run_dir / self.filename, "w", encoding="utf-8", newline="\n")
        self._file.write("t_us,value\n")

    @on(inp)
    def write(self, msg: Scalar) -> None:
        self._file.write(f"{msg.t_us},{msg.value!r}\n")

    def stop(self) -> None:
        self._file.close()
