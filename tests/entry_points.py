"""The entry points run in this process (``python -m ur10fd.<entry> *args`` without a new
interpreter: the imports and Hydra's set-up are paid once per test process), for the folder,
signal and resume policies; one subprocess smoke test per entry point stays in its own file."""

import contextlib
import importlib
import io
import logging
import sys
import traceback

from hydra.core.global_hydra import GlobalHydra


def main_in_process(module: str, args) -> tuple[int, str, str]:
    """``python -m <module> *args`` in this process (the module run as ``__main__``: its preflight
    of the overrides, then its Hydra ``main``): (exit status, stdout, stderr); an exception that
    escapes is shown as the interpreter would (a traceback on stderr, status 1). Hydra's global
    state, the root logger and ``sys.argv`` are restored after."""
    import runpy

    importlib.import_module(module)  # its imports once, as a warm interpreter would have them
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    out, err = io.StringIO(), io.StringIO()
    argv, sys.argv = sys.argv, [module, *args]
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                runpy.run_module(module, run_name="__main__", alter_sys=False)
            except SystemExit:
                raise
            except BaseException:  # noqa: BLE001 - what `python -m` would print
                traceback.print_exc(file=sys.stderr)
                code = 1
    except SystemExit as exc:
        code = 0 if exc.code is None else exc.code
    finally:
        sys.argv = argv
        GlobalHydra.instance().clear()
        for h in root.handlers:
            if h not in handlers:
                with contextlib.suppress(OSError):  # a log file on the "full disk" (as logging.shutdown)
                    h.close()
        root.handlers[:] = handlers
        root.setLevel(level)
    return code, out.getvalue(), err.getvalue()


def script_in_process(path, args) -> tuple[int, str, str]:
    """``python PATH *args`` in this process (``runpy`` as ``__main__``): (exit status, stdout, stderr)."""
    import runpy

    out, err = io.StringIO(), io.StringIO()
    argv, sys.argv = sys.argv, [str(path), *args]
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            runpy.run_path(str(path), run_name="__main__")
    except SystemExit as exc:
        code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
    finally:
        sys.argv = argv
    return code, out.getvalue(), err.getvalue()
