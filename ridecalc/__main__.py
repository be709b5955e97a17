"""``python -m ridecalc`` and the ``ridecalc`` console command.

With ``ridecalc serve`` running, the command is handed to that warm server (ridecalc.server).

The CLI's imports run inside the guard, so a Ctrl-C while they load is an "interrupted", not a
traceback.
"""

import sys


def main() -> None:
    try:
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
