from steadystep.cli import main

raise SystemExit(main())
