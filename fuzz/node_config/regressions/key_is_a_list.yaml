mtm: [MTMR, MTML]
