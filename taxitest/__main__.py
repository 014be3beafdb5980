from taxitest.cli import main

raise SystemExit(main())
