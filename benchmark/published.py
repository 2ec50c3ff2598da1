"""Published numbers to print beside ours: Table 3 of Peralta et al. (solved / total, per batch)
and GenNBV's table on Houses3K (CVPR 2024)."""

#: batch -> (random train Scan-RL, random train Circ, random test Scan-RL, random test Circ,
#:           geometry train Scan-RL, geometry train Circ, geometry test Scan-RL, geometry test Circ)
TABLE3 = {
    1: ("217/225", "225/225", "23/25", "24/25", "218/225", "224/225", "25/25", "25/25"),
    2: ("224/225", "225/225", "25/25", "25/25", "224/225", "225/225", "24/25", "25/25"),
    3: ("182/225", "186/225", "18/25", "22/25", "203/225", "190/225", "16/25", "20/25"),
    4: ("204/225", "206/225", "24/25", "24/25", "193/225", "210/225", "17/25", "20/25"),
    5: ("222/225", "225/225", "25/25", "25/25", "214/225", "225/225", "25/25", "25/25"),
    6: ("213/225", "215/225", "25/25", "25/25", "204/225", "220/225", "20/25", "20/25"),
    7: ("76/210", "137/210", "10/20", "13/20", "197/210", "190/210", "17/20", "20/20"),
    8: ("183/225", "189/225", "18/25", "21/25", "131/225", "185/225", "16/25", "25/25"),
    9: ("155/225", "191/225", "13/25", "19/25", "145/225", "190/225", "11/25", "20/25"),
    10: ("194/225", "214/225", "14/25", "20/25", "214/225", "211/225", "20/25", "25/25"),
    11: ("191/225", "225/225", "18/25", "25/25", "220/225", "225/225", "25/25", "25/25"),
    12: ("195/225", "189/225", "18/25", "18/25", "184/225", "190/225", "19/25", "25/25"),
}
TABLE3_COLUMNS = {("random", "train", "scanrl"): 0, ("random", "train", "circ27"): 1,
                  ("random", "test", "scanrl"): 2, ("random", "test", "circ27"): 3,
                  ("geometry", "train", "scanrl"): 4, ("geometry", "train", "circ27"): 5,
                  ("geometry", "test", "scanrl"): 6, ("geometry", "test", "circ27"): 7}


def cell_ratio(cell: str) -> float:
    """A published ``solved/houses`` cell as a ratio: ``"17/20"`` -> 0.85."""
    solved, houses = cell.split("/")
    return int(solved) / int(houses)


#: GenNBV's Houses3K table: method -> (AUC %, final coverage %, accuracy (Chamfer, cm))
GENNBV = {
    "random": (48.5, 58.2, 1.38),
    "uniform hemisphere": (82.9, 89.7, 0.44),
    "scan-rl": (84.5, 91.6, 0.40),
    "gennbv": (91.2, 98.3, 0.37),
}
