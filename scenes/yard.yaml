name: yard
kind: outdoor
seed: 7
mjcf: null
camera: {mode: mono, width: 346, height: 260, fovy_deg: 60.0, baseline_m: 0.1, msaa_samples: 0}
trajectory:
  kind: lookat
  positions:
  - [1.6076620910258816, 3.9639899628183213, 1.785097020024427]
  - [-2.3076689928565144, 3.2878976311497676, 1.8465753531782894]
  - [-4.700431241621153, 1.0437096548227995, 1.7021934790836108]
  - [-3.850810368598132, -1.7779510301898453, 1.906837460404693]
  - [-0.974086468337972, -4.166450916733642, 1.4206338201505029]
  - [1.9791514016180667, -3.698343224576311, 1.7346954957340386]
  - [4.433767906524719, -1.1314259323347693, 1.6523775863059575]
  - [3.518059932280081, 2.0723524741405916, 1.6584469547841387]
  targets:
  - [-0.7921253053565154, 9.968577506375414, 1.6166469161867243]
  - [-8.169951781019318, 5.766444996340404, 1.4332423086388895]
  - [-9.940441112062915, -1.0897846106499205, 2.1536378777388467]
  - [-2.6618246475413527, -9.639226605166067, 1.3945776475418294]
  - [2.0189906480231232, -9.79406334282126, 2.220667372392148]
  - [9.086835440994815, -4.174855885929547, 1.8553432639485117]
  - [9.961813169195816, -0.8730855525301197, 1.0852840702717326]
  - [-0.6062547363824066, 9.98160584247915, 1.2051038837573427]
  roll_deg: null
  max_speed: 1.5
  max_accel: 2.0
  max_angular_speed_deg: 60.0
  max_angular_accel_deg: 360.0
lighting:
  ambient: [0.2900351713062899, 0.2900351713062899, 0.2900351713062899]
  shadows: false
  lights:
  - kind: directional
    pos: [3.559318729978322, -1.2216441554236233, 10.0]
    dir: [-0.3559318729978322, 0.12216441554236233, -0.9264925025921409]
    diffuse: [0.4953569348812178, 0.4953569348812178, 0.4953569348812178]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
  - kind: directional
    pos: [-5.68920135347757, 1.9319447085208936, 10.0]
    dir: [0.568920135347757, -0.19319447085208935, -0.7993783685014694]
    diffuse: [0.44428468642613317, 0.44428468642613317, 0.44428468642613317]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
sky:
  top: [0.35, 0.5, 0.8]
  bottom: [0.85, 0.88, 0.92]
textures:
  m0:
    kind: mix
    seed: 483628757
    size: 256
    scale: 0.9601995418934706
    contrast: 0.9057437058886917
    mean: 0.3515795913696724
    tint: [1.0625477333023334, 1.1986069004847877, 1.1378428451225968]
    octaves: 3
  m1:
    kind: stripes
    seed: 547328271
    size: 256
    scale: 1.1340915670591758
    contrast: 0.7765918906352836
    mean: 0.5160492056223478
    tint: [0.9839674764218604, 0.9015162134096568, 0.8892128060503867]
    octaves: 3
  m2:
    kind: stripes
    seed: 793573184
    size: 256
    scale: 0.6044810904624911
    contrast: 0.8905167054306109
    mean: 0.39633832431843197
    tint: [0.8462010719926554, 1.0960160604409195, 0.8503033619934977]
    octaves: 3
  m3:
    kind: checker
    seed: 196485315
    size: 256
    scale: 1.2493725856517865
    contrast: 0.7777202827051224
    mean: 0.6114018130078642
    tint: [1.1735751231829346, 1.069858583471263, 1.1208854736809286]
    octaves: 4
  m4:
    kind: blobs
    seed: 2101845077
    size: 256
    scale: 1.3079900316127324
    contrast: 0.811769688840448
    mean: 0.5413989742364996
    tint: [0.8250998645352259, 1.1581690519095378, 0.9397230857751562]
    octaves: 3
  m5:
    kind: checker
    seed: 2078394913
    size: 256
    scale: 0.8580048448270561
    contrast: 0.8351178069139497
    mean: 0.44012602444372106
    tint: [0.8697819809147617, 0.9512491490519908, 0.7983520469658728]
    octaves: 3
  m6:
    kind: blobs
    seed: 413312208
    size: 256
    scale: 1.7134868216934294
    contrast: 0.7933142706835423
    mean: 0.4041657495346735
    tint: [1.2019583940979635, 1.0348595739296387, 0.8227299768804635]
    octaves: 3
  m7:
    kind: stripes
    seed: 81727400
    size: 256
    scale: 1.6514625697311254
    contrast: 0.7637055758849336
    mean: 0.5142905597641205
    tint: [0.93814391806496, 0.9554776410785649, 0.8697446063409224]
    octaves: 3
  m8:
    kind: stripes
    seed: 919595976
    size: 256
    scale: 1.2284881294925765
    contrast: 0.905483222997671
    mean: 0.45326320009880783
    tint: [0.8114460511025047, 1.2335741176986839, 1.0788803650192573]
    octaves: 2
  m9:
    kind: mix
    seed: 324403771
    size: 256
    scale: 1.7201032707689143
    contrast: 0.6018126030354012
    mean: 0.5758932510793262
    tint: [1.009549243247995, 1.1326236916392614, 1.204589656995275]
    octaves: 4
  m10:
    kind: pink
    seed: 1558749761
    size: 256
    scale: 0.8717081792365728
    contrast: 0.6694824017974355
    mean: 0.4589380851651055
    tint: [1.0642309739331455, 1.146511829049017, 1.0065017914111043]
    octaves: 2
  m11:
    kind: pink
    seed: 2044489238
    size: 256
    scale: 1.1333738515765361
    contrast: 0.9431381628082063
    mean: 0.5046568007318812
    tint: [1.0366663588055605, 0.9200340337104199, 0.8857623099043926]
    octaves: 4
  m12:
    kind: pink
    seed: 147565095
    size: 256
    scale: 1.1159962342813956
    contrast: 0.7818301869572506
    mean: 0.635281458674555
    tint: [1.1890939297091403, 0.9558230749534442, 1.2113797880842339]
    octaves: 4
  m13:
    kind: speckle
    seed: 714427993
    size: 256
    scale: 1.0779306716152446
    contrast: 0.6710191132747306
    mean: 0.36521121658168115
    tint: [1.1085429521405614, 1.0648110914201019, 1.2357803542307901]
    octaves: 3
  m14:
    kind: checker
    seed: 658546242
    size: 256
    scale: 1.7536210136837487
    contrast: 0.7630440122713937
    mean: 0.5384302564594721
    tint: [0.9895982474448124, 1.0473424352441394, 1.0796375033045316]
    octaves: 3
  m15:
    kind: mix
    seed: 1567639975
    size: 256
    scale: 0.7358459430302676
    contrast: 0.9196742015358659
    mean: 0.5906109733991851
    tint: [0.9557584117489875, 1.1320150442192343, 1.1576108941458858]
    octaves: 4
  m16:
    kind: mix
    seed: 402660344
    size: 256
    scale: 1.280466982062475
    contrast: 0.6136450443615659
    mean: 0.5271163603504555
    tint: [0.7601077866780734, 0.8763843389762282, 0.8742848866044914]
    octaves: 2
  m17:
    kind: blobs
    seed: 1742870676
    size: 256
    scale: 1.389631297934071
    contrast: 0.8137627749647341
    mean: 0.4073758040254692
    tint: [0.9052850985265974, 1.219170643432307, 1.0191981899386224]
    octaves: 4
  m18:
    kind: stripes
    seed: 649865982
    size: 256
    scale: 1.6353710819024818
    contrast: 0.8789944194961454
    mean: 0.3887413824422974
    tint: [0.8063584958614349, 1.0633059096640605, 1.1487290876831666]
    octaves: 2
  m19:
    kind: speckle
    seed: 776710814
    size: 256
    scale: 1.4664567995118647
    contrast: 0.9035456856503246
    mean: 0.6178843274572369
    tint: [1.0659773623397593, 1.161942744501007, 1.1517563495651642]
    octaves: 2
  m20:
    kind: checker
    seed: 412292504
    size: 256
    scale: 1.5966630387158207
    contrast: 0.7318988234930739
    mean: 0.4615171858323255
    tint: [0.8005494839273294, 0.9402923817502713, 0.8168605944192613]
    octaves: 3
  m21:
    kind: mix
    seed: 281489983
    size: 256
    scale: 0.759847970819614
    contrast: 0.6457394860325468
    mean: 0.3743786933347971
    tint: [0.8998469364452506, 0.7887732861755015, 1.1315904757007407]
    octaves: 4
  m22:
    kind: mix
    seed: 150545384
    size: 256
    scale: 1.5909201380425593
    contrast: 0.8359703466523238
    mean: 0.46121983844787573
    tint: [1.1054407765982668, 0.798403854418234, 1.113662388369272]
    octaves: 4
  m23:
    kind: checker
    seed: 1384099646
    size: 256
    scale: 1.4651673501719729
    contrast: 0.9488699077609597
    mean: 0.6317539876072644
    tint: [0.8128707587670846, 0.8421351064332483, 1.1497684856940715]
    octaves: 4
  m24:
    kind: stripes
    seed: 735031141
    size: 256
    scale: 1.2508438530657258
    contrast: 0.7356315236506059
    mean: 0.5144086304798117
    tint: [0.9390901643954106, 0.9598854661849707, 0.7666696175556234]
    octaves: 4
  m25:
    kind: checker
    seed: 1976913198
    size: 256
    scale: 0.7480576971330892
    contrast: 0.6321334696030633
    mean: 0.6463614745539601
    tint: [0.8239940743810323, 1.1063378380307325, 1.1626617001500201]
    octaves: 2
  m26:
    kind: speckle
    seed: 236686321
    size: 256
    scale: 0.9746768090100348
    contrast: 0.8519119536985014
    mean: 0.48650524494571995
    tint: [0.7838017626370304, 0.9867012938785826, 0.7662791633225965]
    octaves: 2
  m27:
    kind: mix
    seed: 570940477
    size: 256
    scale: 1.2323246400600687
    contrast: 0.6990335037518205
    mean: 0.5048483562532832
    tint: [0.9921213843169656, 0.8418517605101247, 1.084932279908656]
    octaves: 4
  m28:
    kind: pink
    seed: 1773895710
    size: 256
    scale: 1.2077712194257568
    contrast: 0.7740847654768304
    mean: 0.624486770821652
    tint: [1.220795651427959, 0.8653335911505512, 1.2349537867910856]
    octaves: 2
  m29:
    kind: speckle
    seed: 1824702559
    size: 256
    scale: 1.4177720288840265
    contrast: 0.8574890707597603
    mean: 0.44049335082566426
    tint: [1.1644902347808708, 1.1305348862646563, 1.1038603880248914]
    octaves: 2
  m30:
    kind: pink
    seed: 942354178
    size: 256
    scale: 0.9383069023772435
    contrast: 0.8806288193339885
    mean: 0.5608525896767294
    tint: [0.795777036608118, 1.2327138545422869, 1.0376880309058145]
    octaves: 4
  m31:
    kind: pink
    seed: 140262789
    size: 256
    scale: 1.473410478533126
    contrast: 0.6054013669326761
    mean: 0.6375050086985874
    tint: [0.8545187039320532, 1.0258499868264415, 1.1345858509340665]
    octaves: 4
  m32:
    kind: blobs
    seed: 147846832
    size: 256
    scale: 0.6889933173808884
    contrast: 0.8076299376149759
    mean: 0.4166590655681793
    tint: [0.769802789044316, 0.9764098215282038, 1.0655364560800162]
    octaves: 3
materials:
  m0: {texture: m0, texture_size_m: 1.7564833145024554, specular: 0.05, shininess: 0.1}
  m1: {texture: m1, texture_size_m: 1.292661919213753, specular: 0.05, shininess: 0.1}
  m2: {texture: m2, texture_size_m: 0.7401660769904144, specular: 0.05, shininess: 0.1}
  m3: {texture: m3, texture_size_m: 1.098184067207213, specular: 0.05, shininess: 0.1}
  m4: {texture: m4, texture_size_m: 0.37539400958418434, specular: 0.05, shininess: 0.1}
  m5: {texture: m5, texture_size_m: 1.1622147383384538, specular: 0.05, shininess: 0.1}
  m6: {texture: m6, texture_size_m: 0.6207858526112404, specular: 0.05, shininess: 0.1}
  m7: {texture: m7, texture_size_m: 1.2513249198549279, specular: 0.05, shininess: 0.1}
  m8: {texture: m8, texture_size_m: 0.6418421866697719, specular: 0.05, shininess: 0.1}
  m9: {texture: m9, texture_size_m: 0.6367640515425815, specular: 0.05, shininess: 0.1}
  m10: {texture: m10, texture_size_m: 0.4730307195562392, specular: 0.05, shininess: 0.1}
  m11: {texture: m11, texture_size_m: 1.3965405237160007, specular: 0.05, shininess: 0.1}
  m12: {texture: m12, texture_size_m: 0.7030195736310544, specular: 0.05, shininess: 0.1}
  m13: {texture: m13, texture_size_m: 1.4154643971239083, specular: 0.05, shininess: 0.1}
  m14: {texture: m14, texture_size_m: 0.39194469825484557, specular: 0.05, shininess: 0.1}
  m15: {texture: m15, texture_size_m: 1.0233041529751774, specular: 0.05, shininess: 0.1}
  m16: {texture: m16, texture_size_m: 0.6389368542836547, specular: 0.05, shininess: 0.1}
  m17: {texture: m17, texture_size_m: 0.539686418459, specular: 0.05, shininess: 0.1}
  m18: {texture: m18, texture_size_m: 1.2668591567381553, specular: 0.05, shininess: 0.1}
  m19: {texture: m19, texture_size_m: 0.6615123269469992, specular: 0.05, shininess: 0.1}
  m20: {texture: m20, texture_size_m: 0.5237129953684607, specular: 0.05, shininess: 0.1}
  m21: {texture: m21, texture_size_m: 0.3615465798040343, specular: 0.05, shininess: 0.1}
  m22: {texture: m22, texture_size_m: 0.2385272000996622, specular: 0.05, shininess: 0.1}
  m23: {texture: m23, texture_size_m: 0.6662694854319093, specular: 0.05, shininess: 0.1}
  m24: {texture: m24, texture_size_m: 0.6329841311117974, specular: 0.05, shininess: 0.1}
  m25: {texture: m25, texture_size_m: 0.30608453548213765, specular: 0.05, shininess: 0.1}
  m26: {texture: m26, texture_size_m: 0.23406461743575008, specular: 0.05, shininess: 0.1}
  m27: {texture: m27, texture_size_m: 0.5217248477247607, specular: 0.05, shininess: 0.1}
  m28: {texture: m28, texture_size_m: 0.2243173159368659, specular: 0.05, shininess: 0.1}
  m29: {texture: m29, texture_size_m: 0.6539149874934731, specular: 0.05, shininess: 0.1}
  m30: {texture: m30, texture_size_m: 0.5862088818756113, specular: 0.05, shininess: 0.1}
  m31: {texture: m31, texture_size_m: 0.4454425137688274, specular: 0.05, shininess: 0.1}
  m32: {texture: m32, texture_size_m: 0.3173295076021088, specular: 0.05, shininess: 0.1}
objects:
- name: floor
  shape: box
  size: [40.2, 40.2, 0.1]
  pos: [0.0, 0.0, -0.05]
  euler_deg: [0.0, 0.0, 0.0]
  material: m0
  seed: 1763574599
  motion: {kind: static}
- name: fence0
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [11.0, 0.0, 0.6]
  euler_deg: [0.0, 0.0, 90.0]
  material: m1
  seed: 2137820580
  motion: {kind: static}
- name: fence1
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [10.62518408917975, 2.847009496127728, 0.6]
  euler_deg: [0.0, 0.0, 105.0]
  material: m1
  seed: 1503827931
  motion: {kind: static}
- name: fence2
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [9.526279441628827, 5.499999999999999, 0.6]
  euler_deg: [0.0, 0.0, 120.0]
  material: m1
  seed: 1336119721
  motion: {kind: static}
- name: fence3
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [7.778174593052023, 7.778174593052022, 0.6]
  euler_deg: [0.0, 0.0, 135.0]
  material: m1
  seed: 732347575
  motion: {kind: static}
- name: fence4
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [5.500000000000001, 9.526279441628825, 0.6]
  euler_deg: [0.0, 0.0, 150.0]
  material: m1
  seed: 2123775745
  motion: {kind: static}
- name: fence5
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [2.847009496127731, 10.62518408917975, 0.6]
  euler_deg: [0.0, 0.0, 165.0]
  material: m1
  seed: 1001222388
  motion: {kind: static}
- name: fence6
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [6.735557395310443e-16, 11.0, 0.6]
  euler_deg: [0.0, 0.0, 180.0]
  material: m1
  seed: 462371908
  motion: {kind: static}
- name: fence7
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-2.847009496127727, 10.62518408917975, 0.6]
  euler_deg: [0.0, 0.0, 195.0]
  material: m1
  seed: 1814811280
  motion: {kind: static}
- name: fence8
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-5.499999999999997, 9.526279441628827, 0.6]
  euler_deg: [0.0, 0.0, 210.0]
  material: m1
  seed: 344052722
  motion: {kind: static}
- name: fence9
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-7.778174593052022, 7.778174593052023, 0.6]
  euler_deg: [0.0, 0.0, 225.0]
  material: m1
  seed: 1841358262
  motion: {kind: static}
- name: fence10
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-9.526279441628823, 5.5000000000000036, 0.6]
  euler_deg: [0.0, 0.0, 239.99999999999997]
  material: m1
  seed: 1315418783
  motion: {kind: static}
- name: fence11
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-10.62518408917975, 2.8470094961277312, 0.6]
  euler_deg: [0.0, 0.0, 255.0]
  material: m1
  seed: 246345229
  motion: {kind: static}
- name: fence12
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-11.0, 1.3471114790620886e-15, 0.6]
  euler_deg: [0.0, 0.0, 270.0]
  material: m1
  seed: 94364743
  motion: {kind: static}
- name: fence13
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-10.625184089179752, -2.8470094961277237, 0.6]
  euler_deg: [0.0, 0.0, 285.0]
  material: m1
  seed: 955111941
  motion: {kind: static}
- name: fence14
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-9.526279441628827, -5.499999999999997, 0.6]
  euler_deg: [0.0, 0.0, 300.0]
  material: m1
  seed: 76622815
  motion: {kind: static}
- name: fence15
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-7.778174593052027, -7.778174593052018, 0.6]
  euler_deg: [0.0, 0.0, 315.0]
  material: m1
  seed: 303992514
  motion: {kind: static}
- name: fence16
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-5.500000000000005, -9.526279441628823, 0.6]
  euler_deg: [0.0, 0.0, 330.0]
  material: m1
  seed: 1105715322
  motion: {kind: static}
- name: fence17
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-2.8470094961277366, -10.625184089179749, 0.6]
  euler_deg: [0.0, 0.0, 345.0]
  material: m1
  seed: 2083627519
  motion: {kind: static}
- name: fence18
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [-2.0206672185931327e-15, -11.0, 0.6]
  euler_deg: [0.0, 0.0, 360.0]
  material: m1
  seed: 1001169815
  motion: {kind: static}
- name: fence19
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [2.8470094961277232, -10.625184089179752, 0.6]
  euler_deg: [0.0, 0.0, 375.0]
  material: m1
  seed: 1736125124
  motion: {kind: static}
- name: fence20
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [5.499999999999993, -9.52627944162883, 0.6]
  euler_deg: [0.0, 0.0, 389.99999999999994]
  material: m1
  seed: 1969602795
  motion: {kind: static}
- name: fence21
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [7.778174593052021, -7.778174593052024, 0.6]
  euler_deg: [0.0, 0.0, 405.0]
  material: m1
  seed: 1768373432
  motion: {kind: static}
- name: fence22
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [9.526279441628823, -5.500000000000005, 0.6]
  euler_deg: [0.0, 0.0, 420.0]
  material: m1
  seed: 1351253092
  motion: {kind: static}
- name: fence23
  shape: box
  size: [2.8, 0.08, 1.2]
  pos: [10.625184089179749, -2.8470094961277375, 0.6]
  euler_deg: [0.0, 0.0, 434.99999999999994]
  material: m1
  seed: 947894554
  motion: {kind: static}
- name: tree0_trunk
  shape: extrusion
  size: [0.35, 0.35, 1.5176910383137587]
  pos: [0.12864110137635168, 8.23805268918195, 0.7588455191568794]
  euler_deg: [0.0, 0.0, 0.0]
  material: m2
  seed: 574665130
  motion: {kind: static}
- name: tree0_canopy
  shape: icosphere
  size: [2.16272805282895, 2.16272805282895, 1.946455247546055]
  pos: [0.12864110137635168, 8.23805268918195, 2.2746458568038914]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 775808659
  motion: {kind: static}
- name: tree1_trunk
  shape: extrusion
  size: [0.35, 0.35, 1.98455451938731]
  pos: [-5.103938001897551, 4.351870100799688, 0.992277259693655]
  euler_deg: [0.0, 0.0, 0.0]
  material: m4
  seed: 1452665837
  motion: {kind: static}
- name: tree1_canopy
  shape: icosphere
  size: [2.0724075073446437, 2.0724075073446437, 1.8651667566101795]
  pos: [-5.103938001897551, 4.351870100799688, 2.7098971469579354]
  euler_deg: [0.0, 0.0, 0.0]
  material: m5
  seed: 1877066120
  motion: {kind: static}
- name: tree2_trunk
  shape: extrusion
  size: [0.35, 0.35, 2.9174222567174692]
  pos: [3.915156614976874, -5.755195188338454, 1.4587111283587346]
  euler_deg: [0.0, 0.0, 0.0]
  material: m6
  seed: 1898497724
  motion: {kind: static}
- name: tree2_canopy
  shape: icosphere
  size: [2.24060255681595, 2.24060255681595, 2.016542301134355]
  pos: [3.915156614976874, -5.755195188338454, 3.7016331516030516]
  euler_deg: [0.0, 0.0, 0.0]
  material: m7
  seed: 691840439
  motion: {kind: static}
- name: tree3_trunk
  shape: extrusion
  size: [0.35, 0.35, 1.5455254415761674]
  pos: [-4.575440297317809, 4.740208963253981, 0.7727627207880837]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 1267640232
  motion: {kind: static}
- name: tree3_canopy
  shape: icosphere
  size: [1.9620379101305656, 1.9620379101305656, 1.765834119117509]
  pos: [-4.575440297317809, 4.740208963253981, 2.2322387101218655]
  euler_deg: [0.0, 0.0, 0.0]
  material: m9
  seed: 1740593114
  motion: {kind: static}
- name: tree4_trunk
  shape: extrusion
  size: [0.35, 0.35, 1.521406784526916]
  pos: [3.175513089562135, -7.305878867510555, 0.760703392263458]
  euler_deg: [0.0, 0.0, 0.0]
  material: m10
  seed: 385271510
  motion: {kind: static}
- name: tree4_canopy
  shape: icosphere
  size: [2.732561279834059, 2.732561279834059, 2.459305151850653]
  pos: [3.175513089562135, -7.305878867510555, 2.4778032324688364]
  euler_deg: [0.0, 0.0, 0.0]
  material: m11
  seed: 1119195739
  motion: {kind: static}
- name: tree5_trunk
  shape: extrusion
  size: [0.35, 0.35, 2.1399742557543875]
  pos: [-7.956065896940881, -4.416480508555546, 1.0699871278771937]
  euler_deg: [0.0, 0.0, 0.0]
  material: m12
  seed: 539016777
  motion: {kind: static}
- name: tree5_canopy
  shape: icosphere
  size: [2.3794125599981713, 2.3794125599981713, 2.141471303998354]
  pos: [-7.956065896940881, -4.416480508555546, 2.9727686517537473]
  euler_deg: [0.0, 0.0, 0.0]
  material: m13
  seed: 457216867
  motion: {kind: static}
- name: tree6_trunk
  shape: extrusion
  size: [0.35, 0.35, 2.405668537975298]
  pos: [7.182311498167039, 6.126920705398392, 1.202834268987649]
  euler_deg: [0.0, 0.0, 0.0]
  material: m14
  seed: 1364137842
  motion: {kind: static}
- name: tree6_canopy
  shape: icosphere
  size: [1.5804250436032863, 1.5804250436032863, 1.4223825392429577]
  pos: [7.182311498167039, 6.126920705398392, 2.958817303236448]
  euler_deg: [0.0, 0.0, 0.0]
  material: m15
  seed: 1884827857
  motion: {kind: static}
- name: tree7_trunk
  shape: extrusion
  size: [0.35, 0.35, 1.545433250897403]
  pos: [9.29077578115663, 2.804131548983581, 0.7727166254487015]
  euler_deg: [0.0, 0.0, 0.0]
  material: m16
  seed: 356506236
  motion: {kind: static}
- name: tree7_canopy
  shape: icosphere
  size: [1.5273979607770585, 1.5273979607770585, 1.3746581646993528]
  pos: [9.29077578115663, 2.804131548983581, 2.0800225371693735]
  euler_deg: [0.0, 0.0, 0.0]
  material: m17
  seed: 1233503329
  motion: {kind: static}
- name: shed0
  shape: box
  size: [1.5760644689490917, 2.007990125070328, 1.7793043171140812]
  pos: [5.715077975673481, -7.46332478615495, 0.8896521585570406]
  euler_deg: [0.0, 0.0, 79.43586479117265]
  material: m18
  seed: 1069849788
  motion: {kind: static}
- name: shed1
  shape: box
  size: [2.4140013862389, 1.6443685164420652, 2.2426084723701813]
  pos: [-5.426974384461933, -6.456163069536363, 1.1213042361850907]
  euler_deg: [0.0, 0.0, 2.403211507765617]
  material: m19
  seed: 1056223304
  motion: {kind: static}
- name: rock2
  shape: icosphere
  size: [0.44844575497006256, 0.4979113699694485, 0.5744554188829305]
  pos: [-7.252022530654317, 4.3798254188454475, 0.28722770944146525]
  euler_deg: [0.0, 0.0, 208.45964679453152]
  material: m21
  seed: 1946462783
  motion: {kind: static}
- name: rock5
  shape: icosphere
  size: [0.5370115291238622, 0.6847374663658892, 0.41066738546794734]
  pos: [4.445088479195487, 4.414189731589799, 0.20533369273397367]
  euler_deg: [0.0, 0.0, 160.12764879364045]
  material: m24
  seed: 1653212590
  motion: {kind: static}
- name: rock6
  shape: icosphere
  size: [0.7983844040471952, 0.8516780077832322, 0.5324593783863867]
  pos: [-6.09650350606328, 4.382765081750952, 0.26622968919319334]
  euler_deg: [0.0, 0.0, 357.4615891494982]
  material: m25
  seed: 250732642
  motion: {kind: static}
- name: rock7
  shape: hull
  size: [0.6449717602974114, 0.5677638217737808, 0.7502353147966998]
  pos: [-5.304074768536566, 7.103594511059125, 0.3751176573983499]
  euler_deg: [0.0, 0.0, 276.8799564671903]
  material: m26
  seed: 2018273347
  motion: {kind: static}
- name: rock8
  shape: extrusion
  size: [0.3749438293065994, 0.31981435479944137, 0.6020018687918443]
  pos: [-6.597869769959649, -5.667000084238218, 0.3010009343959221]
  euler_deg: [0.0, 0.0, 309.7712449647435]
  material: m27
  seed: 1349765608
  motion: {kind: static}
- name: rock9
  shape: icosphere
  size: [0.5373624643769404, 0.7744882792623176, 0.8240624694874108]
  pos: [-5.4690763218699905, -6.203609085226118, 0.4120312347437054]
  euler_deg: [0.0, 0.0, 352.65482296139425]
  material: m28
  seed: 1637741864
  motion: {kind: static}
- name: rock10
  shape: icosphere
  size: [0.6599848190794365, 0.3398389311019674, 0.441930345843613]
  pos: [-0.6029229887577578, 6.572700620447495, 0.2209651729218065]
  euler_deg: [0.0, 0.0, 273.9454277968036]
  material: m29
  seed: 360005711
  motion: {kind: static}
- name: rock11
  shape: torus
  size: [0.39950237746119677, 0.8516735109119815, 0.6579857024136728]
  pos: [-2.909731607693165, 7.448818844060611, 0.3289928512068364]
  euler_deg: [0.0, 0.0, 185.20788157028872]
  material: m30
  seed: 1759656671
  motion: {kind: static}
- name: rock12
  shape: extrusion
  size: [0.5600948028571457, 0.5490530601552763, 0.7152726772710101]
  pos: [5.768203311959205, -2.8392776655697327, 0.35763633863550504]
  euler_deg: [0.0, 0.0, 241.07653969046612]
  material: m31
  seed: 1006460732
  motion: {kind: static}
- name: rock13
  shape: torus
  size: [0.7322667905206313, 0.613979321979655, 0.7385093131939581]
  pos: [-7.077549518921557, 1.0702493036374587, 0.36925465659697904]
  euler_deg: [0.0, 0.0, 335.56100101517524]
  material: m32
  seed: 610910919
  motion: {kind: static}
physics:
  timestep: 0.001
  gravity: [0.0, 0.0, -9.81]
