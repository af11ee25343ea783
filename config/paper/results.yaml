# The paper's reported numbers (../shared/paper/diseil.tex), each under the table or figure
# it comes from, so `diseil report BENCH_DIR` prints them beside ours. Values are as
# printed: success rates in per cent, [mean, s.e.] pairs; a setting is task/obs.
# Nothing in the code carries a paper number; add or correct them here only.

table1:
  source: "Table 1 (tab:main): held-out success (%) after B = 20; 9 GridWorld seeds, 5 robot seeds"
  budget: 20
  rows:
    gridworld/state: {d0_size: 20, initial_sr: 48.9, methods: {safedagger: [85.3, 0.9], dropoutdagger: [84.9, 0.8], ensembledagger: [86.2, 0.7], thriftydagger: [86.8, 0.7], stagger: [85.7, 0.5], diseil: [92.4, 0.4]}}
    gridworld/image: {d0_size: 20, initial_sr: 47.0, methods: {safedagger: [88.8, 0.9], dropoutdagger: [88.4, 0.7], ensembledagger: [88.8, 0.9], thriftydagger: [88.7, 0.6], stagger: [89.1, 0.8], diseil: [91.3, 0.6]}}
    pusht/state: {d0_size: 20, initial_sr: 46.2, methods: {safedagger: [82.0, 3.0], dropoutdagger: [84.8, 2.7], ensembledagger: [85.9, 2.6], thriftydagger: [83.2, 3.2], diffdagger: [94.1, 2.0], diseil: [96.1, 1.6]}}
    pusht/image: {d0_size: 20, initial_sr: 43.3, methods: {safedagger: [78.1, 3.5], dropoutdagger: [82.1, 3.1], ensembledagger: [83.2, 3.0], thriftydagger: [79.3, 3.6], diffdagger: [89.0, 2.1], diseil: [92.6, 2.2]}}
    lift/state: {d0_size: 8, initial_sr: 67.2, methods: {safedagger: [99.2, 0.7], dropoutdagger: [99.2, 0.4], ensembledagger: [99.2, 0.4], thriftydagger: [100.0, 0.0], diffdagger: [99.2, 0.4], diseil: [100.0, 0.0]}}
    lift/image: {d0_size: 8, initial_sr: 66.4, methods: {safedagger: [99.6, 0.4], dropoutdagger: [97.2, 1.6], ensembledagger: [98.8, 0.7], thriftydagger: [99.6, 0.4], diffdagger: [99.6, 0.4], diseil: [100.0, 0.0]}}
    wipe/state: {d0_size: 12, initial_sr: 47.7, methods: {safedagger: [88.0, 1.1], dropoutdagger: [88.6, 1.8], ensembledagger: [86.8, 1.9], thriftydagger: [89.0, 1.1], diffdagger: [90.4, 2.7], diseil: [93.1, 1.3]}}
    wipe/image: {d0_size: 12, initial_sr: 45.2, methods: {safedagger: [69.6, 2.4], dropoutdagger: [83.2, 3.0], ensembledagger: [84.4, 3.2], thriftydagger: [69.2, 4.0], diffdagger: [88.6, 1.4], diseil: [92.3, 1.4]}}
    door/state: {d0_size: 4, initial_sr: 56.8, methods: {safedagger: [91.8, 2.1], dropoutdagger: [92.5, 1.2], ensembledagger: [88.8, 3.1], thriftydagger: [89.6, 1.7], diffdagger: [93.2, 1.9], diseil: [96.6, 1.9]}}
    door/image: {d0_size: 4, initial_sr: 43.1, methods: {safedagger: [82.4, 1.4], dropoutdagger: [81.8, 1.5], ensembledagger: [83.0, 4.9], thriftydagger: [82.8, 1.2], diffdagger: [84.2, 1.6], diseil: [88.6, 1.5]}}

budget:
  source: "Figure fig:budget and its paragraph: DISEIL's margin over the strongest baseline (points), averaged over gridworld/image, pusht/state and door/image"
  settings: [gridworld/image, pusht/state, door/image]
  mean_margin: {10: 9.07, 20: 2.87, 40: 2.83}

goodness:
  source: "Table 2 (tab:infogain): per-demonstration goodness, mean ± s.e.; no GridWorld row"
  rows:
    pusht/state: {diffdagger: [1.57, 0.49], diseil: [2.81, 0.93]}
    pusht/image: {diffdagger: [1.80, 0.49], diseil: [2.82, 0.77]}
    lift/state: {diffdagger: [1.61, 0.50], diseil: [2.64, 0.74]}
    lift/image: {diffdagger: [1.36, 0.38], diseil: [2.93, 0.75]}
    wipe/state: {diffdagger: [1.43, 0.36], diseil: [2.91, 0.90]}
    wipe/image: {diffdagger: [1.95, 0.52], diseil: [3.62, 0.98]}
    door/state: {diffdagger: [1.84, 0.50], diseil: [3.43, 0.95]}
    door/image: {diffdagger: [1.58, 0.41], diseil: [3.00, 0.89]}

ladder:
  source: "Table tab:ladder: final held-out success (%), B = 20"
  rows:
    gridworld/image: {a2-random: 89.1, a8-fallback: 89.5, a3-greedy: 89.1, diseil: 91.3}
    pusht/state: {a2-random: 82.3, a8-fallback: 92.5, a3-greedy: 92.0, diseil: 96.1}
    door/image: {a2-random: 80.0, a8-fallback: 84.2, a3-greedy: 81.8, diseil: 88.6}

knockouts:
  source: "Table tab:knockouts: change in final success (points) against full DISEIL"
  components:
    a3-greedy: the clustering step
    a8-fallback: the prescription, fallback rule promoted
    a6-no-constraints: the environmental constraints
    a4-select-representative: the prescription model
    a5-no-vlm: the vision-language model
    a7-rule-no-bridge: bridging placement
    a1-no-memory: the cluster memory
  rows:
    gridworld/image: {a3-greedy: -2.2, a8-fallback: -1.8, a6-no-constraints: -1.5, a4-select-representative: -0.5, a5-no-vlm: -0.6, a7-rule-no-bridge: -1.3, a1-no-memory: -0.6}
    pusht/state: {a3-greedy: -4.1, a8-fallback: -3.6, a6-no-constraints: -2.7, a4-select-representative: -1.9, a5-no-vlm: -2.0, a7-rule-no-bridge: -1.1, a1-no-memory: -0.4}
    door/image: {a3-greedy: -6.8, a8-fallback: -4.4, a6-no-constraints: -2.9, a4-select-representative: -1.6, a5-no-vlm: -1.4, a7-rule-no-bridge: -1.4, a1-no-memory: -1.2}

a11:
  source: "Paragraph 'A11, the cluster count': a fixed k's cost (points) against the adaptive rule, averaged over the 3 ablation settings"
  mean_cost: {a11-k2: -4.1, a11-k3: -4.6, a11-k4: -7.4, a11-k5: -6.7}
  best_fixed_k: {gridworld/image: 3, pusht/state: 2, door/image: 5}

a13:
  source: "Table tab:purity: purity against the prescription model's root-cause labels, causes per cluster, silhouette"
  rows:
    gridworld/image: {purity: 0.89, causes: 1.62, silhouette: 0.58}
    pusht/state: {purity: 0.91, causes: 1.35, silhouette: 0.64}
    door/image: {purity: 0.84, causes: 1.86, silhouette: 0.56}

a14:
  source: "Paragraph 'A14': share of clustered rounds choosing k (%), pooled over the 3 ablation settings (308 rounds), and the share of rounds that never cluster"
  k_share: {2: 14.9, 3: 26.3, 4: 23.4, 5: 21.4, 6: 14.0}
  unclustered_share: {gridworld/image: 21, pusht/state: 15, door/image: 20}

a15:
  source: "Paragraph 'A15, the bridged share': accepted prescriptions that bridge (%)"
  bridged_share: {gridworld/image: 24, pusht/state: 28, door/image: 21}

cost:
  source: "Table tab:cost (A17), protocol P1 (first round): seconds per round and tokens, DISEIL against SafeDAgger"
  rows:
    door/state: {baseline: 737.0, diseil: 1054.0, shared: 783.0, add_on: 270.0, tokens: 11511}
    door/image: {baseline: 1247.0, diseil: 1474.0, shared: 1180.0, add_on: 293.0, tokens: 11379}
    wipe/image: {baseline: 1468.0, diseil: 2195.0, shared: 1491.0, add_on: 700.0, tokens: 9560}
    pusht/image: {baseline: 688.0, diseil: 1891.0, shared: 652.5, add_on: 1232.1, tokens: 12116}
    gridworld/image: {baseline: 54.6, diseil: 118.0, shared: 51.1, add_on: 62.6, tokens: 9735}

confidence:
  source: "Section on prescription confidence: Pearson r of the reported confidence with the round's change in success rate"
  r: {gridworld/state: 0.88, gridworld/image: 0.82, pusht/state: 0.87, pusht/image: 0.88, lift/state: 0.88, lift/image: 0.89, wipe/state: 0.82, wipe/image: 0.86, door/state: 0.83, door/image: 0.82}
