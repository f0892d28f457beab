"""core.signals: SIGTERM as an interruption, also when it lands inside a finalizer (the flaky traceback of a sweep
stopped while numba wrote its cache: "Exception ignored in ... KeyboardInterrupt", and the run went on)."""

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import os, signal, sys
    from scone_py.core import signals

    if sys.argv[1] == "hook":
        signals.interrupt_on_signals()
    else:  # the handler alone, as before core.signals
        signal.signal(signal.SIGTERM, signals.raise_interrupt)

    class Finalized:
        def __del__(self):  # the signal arrives while a finalizer runs; its handler raises here
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(100000):
                pass

    try:
        Finalized()
        for _ in range(10 ** 7):
            pass
        print("went on")
    except KeyboardInterrupt:
        print("interrupted")
""")


def _run(mode):
    p = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=60)
    return p.stdout.strip(), p.stderr


def test_an_interrupt_raised_inside_a_finalizer_reaches_the_main_thread_quietly():
    out, err = _run("hook")
    assert out == "interrupted"
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_without_the_hook_python_prints_it_and_goes_on():
    """The control: the same script with only the signal handler shows what the hook is for."""
    out, err = _run("plain")
    assert out == "went on"
    assert "Exception ignored" in err and "KeyboardInterrupt" in err


def test_other_unraisable_exceptions_still_reach_the_previous_hook():
    script = textwrap.dedent("""
        import sys
        from scone_py.core import signals
        seen = []
        sys.unraisablehook = lambda u: seen.append(u.exc_type.__name__)
        signals.interrupt_on_signals()
        class Broken:
            def __del__(self):
                raise ValueError("in a finalizer")
        Broken()
        print(seen)
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert p.stdout.strip() == "['ValueError']", p.stderr
