"""The references' utility per slot on the results page's 16 scoring episodes (seed
12345), by the environment's values that differ from the defaults: generated from
docs/results/*/references/ by ``python scripts/results_page.py`` (``--check`` holds it)."""
# ruff: noqa: E501 (generated)
EPISODES = 16
SEED = 12345
#: ``{env values that differ from the defaults: {reference: utility per slot}}``.
REFERENCES = {
    (): {'random': -879.6790058612823, 'greedy': 423.62202394008636, 'optimum': 950.3484954833984},
    ('delay="per_task"',): {'random': 1683.9436416625977, 'greedy': 3484.7450561523438, 'optimum': 3688.9768829345703},
    ('delay="per_task"', 'num_sensors=20'): {'random': 830.2050933837891, 'greedy': 1728.4467239379883, 'optimum': 1810.4676666259766},
    ('delay="per_task"', 'num_sensors=20', 'num_uavs=10'): {'random': 831.8070793151855, 'greedy': 1728.2947311401367, 'optimum': 1823.1845321655273},
    ('delay="per_task"', 'num_sensors=50'): {'random': 2120.5386505126953, 'greedy': 4410.29052734375, 'optimum': 4579.089874267578},
    ('delay="per_task"', 'num_sensors=50', 'num_uavs=10'): {'random': 2126.7119750976562, 'greedy': 4385.952606201172, 'optimum': 4617.234558105469},
    ('delay="per_task"', 'num_sensors=60'): {'random': 2533.360885620117, 'greedy': 5210.4822998046875, 'optimum': 5500.969909667969},
    ('delay="per_task"', 'num_sensors=80'): {'random': 3397.1394653320312, 'greedy': 7055.847839355469, 'optimum': 7317.131134033203},
    ('delay="per_task"', 'num_uavs=10'): {'random': 1699.8452835083008, 'greedy': 3550.4768981933594, 'optimum': 3710.133255004883},
    ('delay="per_task"', 'num_uavs=3'): {'random': 1686.0382461547852, 'greedy': 3476.3023529052734, 'optimum': 3628.909423828125},
    ('delay="per_task"', 'num_uavs=7'): {'random': 1705.6526336669922, 'greedy': 3535.157455444336, 'optimum': 3700.153839111328},
    ('delay="per_task"', 'uav_frequency=[1000.0, 1000.0]'): {'random': 1884.847152709961, 'greedy': 3887.583038330078, 'optimum': 3887.583038330078},
    ('delay="per_task"', 'uav_frequency=[2000.0, 2000.0]'): {'random': 1909.5472030639648, 'greedy': 3937.083969116211, 'optimum': 3937.083969116211},
    ('delay="per_task"', 'uav_frequency=[250.0, 250.0]'): {'random': 1736.6464538574219, 'greedy': 3590.5770721435547, 'optimum': 3590.5770721435547},
    ('delay="per_task"', 'uav_frequency=[500.0, 500.0]'): {'random': 1835.446891784668, 'greedy': 3788.581024169922, 'optimum': 3788.581024169922},
    ('num_sensors=20',): {'random': 234.26447248458862, 'greedy': 815.4600162506104, 'optimum': 1066.9122924804688},
    ('num_sensors=20', 'num_uavs=10'): {'random': 528.9219493865967, 'greedy': 1243.258373260498, 'optimum': 1512.0244750976562},
    ('num_sensors=50',): {'random': -1573.3102111816406, 'greedy': 100.38171362876892, 'optimum': 800.6290760040283},
    ('num_sensors=50', 'num_uavs=10'): {'random': 271.7944020628929, 'greedy': 1623.663372039795, 'optimum': 2397.9561462402344},
    ('num_sensors=60',): {'random': -3326.488235473633, 'greedy': -415.47914481163025, 'optimum': 288.38607582449913},
    ('num_sensors=80',): {'random': -5761.720672607422, 'greedy': -1328.6123695373535, 'optimum': -525.8787810206413},
    ('num_uavs=10',): {'random': 522.1264019012451, 'greedy': 1780.3554077148438, 'optimum': 2287.370864868164},
    ('num_uavs=3',): {'random': -2566.32218170166, 'greedy': -426.73251485824585, 'optimum': -78.10082322359085},
    ('num_uavs=7',): {'random': -6.313996315002441, 'greedy': 1109.790599822998, 'optimum': 1655.2384185791016},
    ('uav_frequency=[1000.0, 1000.0]',): {'random': 895.6810913085938, 'greedy': 2728.266876220703, 'optimum': 2867.161422729492},
    ('uav_frequency=[2000.0, 2000.0]',): {'random': 1113.6869468688965, 'greedy': 3171.8136596679688, 'optimum': 3263.3536529541016},
    ('uav_frequency=[250.0, 250.0]',): {'random': -412.35432720184326, 'greedy': 533.0741786956787, 'optimum': 891.9493370056152},
    ('uav_frequency=[500.0, 500.0]',): {'random': 459.669282913208, 'greedy': 1853.9385452270508, 'optimum': 2072.6739501953125},
}
