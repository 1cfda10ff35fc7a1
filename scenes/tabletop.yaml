name: tabletop
kind: tabletop
seed: 7
mjcf: null
camera: {mode: mono, width: 346, height: 260, fovy_deg: 60.0, baseline_m: 0.1, msaa_samples: 0}
trajectory:
  kind: lookat
  positions:
  - [1.8028438266504274, -0.29538785754800334, 1.3350269455304766]
  - [0.7308895186272065, 1.2199712296697274, 1.52511765739835]
  - [-0.8381323707042541, 1.0505731575114505, 1.530733297055992]
  - [-1.3650784440521195, -0.14878403652912003, 1.394143211919131]
  - [-1.039056360664761, -1.0396439566338191, 1.317032308717875]
  - [0.5593623760412803, -1.4968694124603654, 1.3739726590220918]
  targets:
  - [-0.3464189762485829, 0.12499045728400218, 0.8362429400743528]
  - [-0.2888529183697153, -0.1729387440654776, 0.8871641642339879]
  - [0.06239218163139765, -0.24694003547742452, 0.8210103881635749]
  - [0.398943220739826, -0.018160596787482434, 0.8579622658707864]
  - [0.07939258730613936, 0.24502616017927956, 0.88330489600625]
  - [-0.08147841348039632, 0.24475854503143563, 0.784076925137003]
  roll_deg: null
  max_speed: 0.6
  max_accel: 2.0
  max_angular_speed_deg: 60.0
  max_angular_accel_deg: 360.0
lighting:
  ambient: [0.3226364152950897, 0.3226364152950897, 0.3226364152950897]
  shadows: false
  lights:
  - kind: directional
    pos: [-0.13223397139343895, -0.1320784979901463, 2.9]
    dir: [0.15199307056717123, 0.1518143655059153, -0.976652704355852]
    diffuse: [0.47583411199660175, 0.47583411199660175, 0.47583411199660175]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
  - kind: directional
    pos: [-0.17686135520795007, -0.17276128770522597, 2.9]
    dir: [0.2032889140321265, 0.19857619276462757, -0.9587706259052496]
    diffuse: [0.5651189201144052, 0.5651189201144052, 0.5651189201144052]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
sky: null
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
    kind: mix
    seed: 246345229
    size: 256
    scale: 0.6428163345283153
    contrast: 0.7802110870949795
    mean: 0.48986180759758674
    tint: [0.8576543491177995, 0.8301060169289223, 1.0562698021365153]
    octaves: 2
  m3:
    kind: blobs
    seed: 2132991553
    size: 256
    scale: 0.8308825727823728
    contrast: 0.8422112423086436
    mean: 0.41018201719609854
    tint: [1.007058823299757, 0.9984367176967521, 0.8737574610136654]
    octaves: 2
  m4:
    kind: stripes
    seed: 1473219434
    size: 256
    scale: 1.3178208806486558
    contrast: 0.6207380748209262
    mean: 0.4662895403332186
    tint: [1.0205719106882443, 1.003886118150175, 1.1856696883464404]
    octaves: 3
  m5:
    kind: checker
    seed: 514459690
    size: 256
    scale: 1.082997957724778
    contrast: 0.633846432876111
    mean: 0.6403484153146464
    tint: [1.088225121906394, 0.8253940095841843, 0.9701567335940937]
    octaves: 4
  m6:
    kind: mix
    seed: 1611082394
    size: 256
    scale: 1.2627917852007164
    contrast: 0.663193374457119
    mean: 0.6152170682589411
    tint: [1.0348595739296387, 0.8227299768804635, 0.8462317474841662]
    octaves: 4
  m7:
    kind: pink
    seed: 1412530412
    size: 256
    scale: 1.1138642956673777
    contrast: 0.7833090377686681
    mean: 0.6118427625694323
    tint: [0.7651751471920558, 0.8114460511025047, 1.2335741176986839]
    octaves: 4
  m8:
    kind: stripes
    seed: 1954144750
    size: 256
    scale: 0.8152872330805758
    contrast: 0.7211215036893674
    mean: 0.6344372184232445
    tint: [1.1129247102755435, 0.863211741348572, 0.8492605739963364]
    octaves: 3
  m9:
    kind: stripes
    seed: 1804248796
    size: 256
    scale: 0.7348868897910947
    contrast: 0.8113226588609028
    mean: 0.49375894846688745
    tint: [0.7753520276361352, 0.8564540974876695, 1.207732198561954]
    octaves: 2
  m10:
    kind: speckle
    seed: 656826585
    size: 256
    scale: 0.7992133836566604
    contrast: 0.8372557979985582
    mean: 0.3563226063331673
    tint: [0.8437516671779832, 1.0335279091926979, 0.7694929205165226]
    octaves: 3
  m11:
    kind: speckle
    seed: 1345638635
    size: 256
    scale: 1.5569498104396002
    contrast: 0.7098025152007853
    mean: 0.6088427704756204
    tint: [0.9193300416901092, 0.9090015989311411, 0.8063584958614349]
    octaves: 3
  m12:
    kind: mix
    seed: 1653212590
    size: 256
    scale: 1.5967688080943905
    contrast: 0.9218121712068854
    mean: 0.4662296891931933
    tint: [0.9437593195008657, 1.0240143841330194, 1.110820109259831]
    octaves: 3
materials:
  m0: {texture: m0, texture_size_m: 1.7564833145024554, specular: 0.05, shininess: 0.1}
  m1: {texture: m1, texture_size_m: 2.1889928788206294, specular: 0.05, shininess: 0.1}
  m2: {texture: m2, texture_size_m: 2.3757516597892785, specular: 0.05, shininess: 0.1}
  m3: {texture: m3, texture_size_m: 0.5586754174215447, specular: 0.05, shininess: 0.1}
  m4: {texture: m4, texture_size_m: 0.39382180775492404, specular: 0.05, shininess: 0.1}
  m5: {texture: m5, texture_size_m: 0.603059097566771, specular: 0.05, shininess: 0.1}
  m6: {texture: m6, texture_size_m: 0.5849430231334884, specular: 0.05, shininess: 0.1}
  m7: {texture: m7, texture_size_m: 0.5541745893738288, specular: 0.05, shininess: 0.1}
  m8: {texture: m8, texture_size_m: 0.5439996305666726, specular: 0.05, shininess: 0.1}
  m9: {texture: m9, texture_size_m: 0.595565003965438, specular: 0.05, shininess: 0.1}
  m10: {texture: m10, texture_size_m: 0.386342118231917, specular: 0.05, shininess: 0.1}
  m11: {texture: m11, texture_size_m: 0.2774827648845949, specular: 0.05, shininess: 0.1}
  m12: {texture: m12, texture_size_m: 0.2826896926099587, specular: 0.05, shininess: 0.1}
objects:
- name: floor
  shape: box
  size: [6.2, 6.2, 0.1]
  pos: [0.0, 0.0, -0.05]
  euler_deg: [0.0, 0.0, 0.0]
  material: m0
  seed: 1763574599
  motion: {kind: static}
- name: wall_n
  shape: box
  size: [6.0, 0.1, 3.0]
  pos: [0.0, 3.05, 1.5]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 2137820580
  motion: {kind: static}
- name: wall_s
  shape: box
  size: [6.0, 0.1, 3.0]
  pos: [0.0, -3.05, 1.5]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 1503827931
  motion: {kind: static}
- name: wall_e
  shape: box
  size: [0.1, 6.0, 3.0]
  pos: [3.05, 0.0, 1.5]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 1336119721
  motion: {kind: static}
- name: wall_w
  shape: box
  size: [0.1, 6.0, 3.0]
  pos: [-3.05, 0.0, 1.5]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 732347575
  motion: {kind: static}
- name: ceiling
  shape: box
  size: [6.0, 6.0, 0.1]
  pos: [0.0, 0.0, 3.05]
  euler_deg: [0.0, 0.0, 0.0]
  material: m2
  seed: 1768373432
  motion: {kind: static}
- name: table_top
  shape: box
  size: [1.6, 1.0, 0.04]
  pos: [0.0, 0.0, 0.73]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1050150559
  motion: {kind: static}
- name: table_leg0
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-0.75, -0.45, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 8019223
  motion: {kind: static}
- name: table_leg1
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-0.75, 0.45, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1326161204
  motion: {kind: static}
- name: table_leg2
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [0.75, -0.45, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1782513926
  motion: {kind: static}
- name: table_leg3
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [0.75, 0.45, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1425262066
  motion: {kind: static}
- name: item1
  shape: box
  size: [0.11084386786711924, 0.22726310925635745, 0.1568602538750004]
  pos: [0.45377623540777234, 0.09880050796647621, 0.8284301269375002]
  euler_deg: [0.0, 0.0, 32.93841782269644]
  material: m4
  seed: 484582550
  motion: {kind: static}
- name: item2
  shape: box
  size: [0.21510423972562437, 0.13209477259455937, 0.2459620980381321]
  pos: [0.11767080202184599, 0.07433507844640813, 0.872981049019066]
  euler_deg: [0.0, 0.0, 229.6787690837996]
  material: m5
  seed: 461717654
  motion: {kind: static}
- name: item3
  shape: torus
  size: [0.11707981548102335, 0.22607463496840585, 0.18582080028430623]
  pos: [-0.4808914170842551, 0.24341795794784665, 0.8429104001421531]
  euler_deg: [0.0, 0.0, 325.41004375053365]
  material: m6
  seed: 1252956126
  motion: {kind: static}
- name: item4
  shape: torus
  size: [0.14886874119467824, 0.1640506878506097, 0.12121102885824278]
  pos: [0.3363914387482101, -0.3506289498408859, 0.8106055144291214]
  euler_deg: [0.0, 0.0, 133.98669812347342]
  material: m7
  seed: 739186778
  motion: {kind: static}
- name: item5
  shape: torus
  size: [0.08598516979309048, 0.13959169367350518, 0.21489869281905866]
  pos: [-0.6781021680148114, 0.10226225588420496, 0.8574493464095293]
  euler_deg: [0.0, 0.0, 184.68128981599506]
  material: m8
  seed: 2118343199
  motion: {kind: static}
- name: item6
  shape: icosphere
  size: [0.19624632181341337, 0.1796282147396387, 0.2445965346077002]
  pos: [-0.21650298560343512, -0.07059238045218919, 0.8722982673038501]
  euler_deg: [0.0, 0.0, 73.04823079686584]
  material: m9
  seed: 1277076035
  motion: {kind: static}
- name: item7
  shape: icosphere
  size: [0.15942778906528368, 0.23397073266913915, 0.06886392521123856]
  pos: [-0.5997626458766705, -0.32475428879185053, 0.7844319626056193]
  euler_deg: [0.0, 0.0, 89.48511835523384]
  material: m10
  seed: 1224219456
  motion: {kind: static}
- name: item8
  shape: extrusion
  size: [0.16913500216898314, 0.06754041950721, 0.21231623696745594]
  pos: [0.633921677941942, 0.27537593221043843, 0.8561581184837279]
  euler_deg: [0.0, 0.0, 18.255472547782034]
  material: m11
  seed: 1711817010
  motion: {kind: static}
- name: item9
  shape: icosphere
  size: [0.1970460905905966, 0.144511814641088, 0.131854262470256]
  pos: [-0.10555273194316772, -0.3339620486219502, 0.815927131235128]
  euler_deg: [0.0, 0.0, 195.2531559197177]
  material: m12
  seed: 63481392
  motion: {kind: static}
physics:
  timestep: 0.001
  gravity: [0.0, 0.0, -9.81]
