from flexfin.cli import main

main()
