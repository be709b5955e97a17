"""``python -m ridecalc`` and the ``ridecalc`` console command.

With ``ridecalc serve`` running, the command is handed to that warm server (ridecalc.server).

The CLI's imports run inside the guard, so a Ctrl-C while they load is an "interrupted", not a
traceback. A memory limit (``ulimit -v``) is seen to first, before numpy loads (ridecalc.limits): a
limit too small for ridecalc is one line and exit 2, and nothing is run or written.
"""

import sys


def main() -> None:
    try:
        from ridecalc import limits

        why = limits.problem(sys.argv[1:])
        if why is not None:
            sys.stderr.write(f"error: {why}\n")
            sys.exit(2)
        limits.cap_threads()
        code = None
        if sys.argv[1:2] != ["serve"]:
            from ridecalc import server  # light: a running server takes the command (see there)

            code = server.forward(sys.argv[1:])
        if code is None:
            from ridecalc.cli import main as cli_main

            code = cli_main()
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = 130
    sys.exit(code)


if __name__ == "__main__":
    main()
