from trailsim_analysis.cli import main

raise SystemExit(main())
