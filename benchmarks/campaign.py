"""Campaign throughput: samples/s, scenario-steps/s and peak memory of a campaign (prints a table).

    python benchmarks/campaign.py --samples 10000
"""

from mobman.campaign.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
