from ridecalc.cli import main

main()
