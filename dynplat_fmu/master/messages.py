"""What the run's FMUs say: one logger for every instance, which shows messages from a level up and
keeps each instance's last error, and the error that names the instance, the variable and the time
of a refused call."""
from __future__ import annotations

from pathlib import Path

from fmpy.fmi2 import fmi2CallbackLoggerTYPE

from ..fmu import host


class SimulationError(Exception):
    """An FMU refused a call: names the instance, the variable (if any) and the time.

    Parameters
    ----------
    instance : str
        The component.
    time : float
        The simulated time of the call, s.
    what : str
        The call, e.g. "doStep".
    message : str
        The FMU's message (joined into one line).
    variable : str or None
        The variable the call concerned.
    """

    partial: Path | None = None   # set by run(): the file holding the rows computed before
    in_setup = False              # refused while instantiating or initialising: the values given are wrong

    def __init__(self, instance: str, time: float, what: str, message: str = "", variable: str | None = None):
        self.instance, self.time, self.variable = instance, time, variable
        where = f"{instance}.{variable}" if variable else instance
        message = " ".join(message.split())  # FMU messages may span lines; this is one
        super().__init__(f"{where} at t = {time:.6g} s: {what}" + (f": {message}" if message else ""))


class Messages:
    """One logger for all instances (fmpy's C proxy keeps a single Python callback): an error is
    kept as its instance's last message (`take`), a lower status printed from `lowest_shown` up.

    Parameters
    ----------
    lowest_shown : int
        The lowest FMI status printed (host.STATUS's index; len(host.STATUS): none).
    """

    def __init__(self, lowest_shown: int):
        self.last: dict[str, str] = {}
        self.lowest_shown = lowest_shown
        self.callback = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks = host.callback_functions(self.callback)

    def callbacks(self):
        """(None, the callbacks): every instance of the run shares them and its componentEnvironment,
        so that a sweep's kept instances match the next run's (fmu/host.py's "Reuse"); the messages
        are told apart by instance name."""
        return None, self._callbacks

    def _log(self, env, instance, status, category, message):
        name, text = instance.decode(), message.decode(errors="replace")
        # The product's FMUs start each message with their instance name for hosts that print the
        # message alone (fmpy's console); this host names the instance itself.
        text = text.removeprefix(f"{name}: ")
        if status >= 2:
            self.last[name] = text
        elif status >= self.lowest_shown:
            self.echo_message(name, status, text)

    def echo_message(self, name, status, text):
        """Print one message, until the reader of standard output has gone.

        Parameters
        ----------
        name : str
            The instance.
        status : int
            Its fmi2Status.
        text : str
            The message.
        """
        try:
            print(f"[{host.STATUS[status] if status < len(host.STATUS) else status}] {name}: {text}")
        except BrokenPipeError:
            # A reader that closed the pipe (`| head`) wants no more; raised inside fmpy's C
            # callback the error would only be printed as a traceback, and the run goes on.
            self.lowest_shown = len(host.STATUS)

    def take(self, name: str) -> str:
        """The last error the instance logged ("" if none), forgotten once taken.

        Parameters
        ----------
        name : str
            The instance.
        """
        return self.last.pop(name, "")
