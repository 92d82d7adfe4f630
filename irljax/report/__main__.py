from irljax.report import main

main()
