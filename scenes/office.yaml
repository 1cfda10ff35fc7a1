name: office
kind: room
seed: 7
mjcf: null
camera: {mode: mono, width: 346, height: 260, fovy_deg: 60.0, baseline_m: 0.1, msaa_samples: 0}
trajectory:
  kind: lookat
  positions:
  - [-0.4143843705137665, 0.736000983895227, 1.266603321174839]
  - [-1.0581516354315832, 0.3488207391798028, 1.3346221498366952]
  - [-0.7013005094325238, -0.7132206791919092, 1.2935716932703594]
  - [0.08129399898727234, -0.8971450785314833, 1.5554407765982667]
  - [0.8280307325980277, -0.6528388066624333, 1.6128833908510662]
  - [0.8641929232547881, 0.08791828720226197, 1.4593881170301475]
  - [0.2664404023356203, 0.8332716675997582, 1.468060021189686]
  targets:
  - [-1.3509066126101823, 2.635707846121909, 0.4975147733391886]
  - [-3.067360131426172, 0.5592480811672904, 1.3993531720024812]
  - [-1.3951446861102257, -2.6154705497504853, 1.4607069576665763]
  - [0.03560482597662137, -2.9227206404971007, 1.272789732086253]
  - [3.080623876751528, -0.491348460261819, 0.8448793537915031]
  - [2.3349348117720767, 1.9427075688853956, 0.6290058441876126]
  - [-0.9786568170096872, 2.7758884824708034, 1.4759040769110157]
  roll_deg: null
  max_speed: 0.8
  max_accel: 2.0
  max_angular_speed_deg: 60.0
  max_angular_accel_deg: 360.0
lighting:
  ambient: [0.39087699380363217, 0.39087699380363217, 0.39087699380363217]
  shadows: false
  lights:
  - kind: directional
    pos: [-0.1708877158809475, -0.17248754441108502, 2.8102742760980775]
    dir: [0.20269399483457343, 0.20459158960405244, -0.9576311533786319]
    diffuse: [0.5498842428470356, 0.5498842428470356, 0.5498842428470356]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
  - kind: directional
    pos: [0.27575651445146593, 0.35330525411918545, 2.8102742760980775]
    dir: [-0.32708137754480415, -0.41906378690995216, -0.8469966440099297]
    diffuse: [0.5991927912578284, 0.5991927912578284, 0.5991927912578284]
    specular: [0.05, 0.05, 0.05]
    cutoff_deg: 60.0
    castshadow: null
sky: null
textures:
  m0:
    kind: mix
    seed: 11307155
    size: 256
    scale: 1.5854741020593197
    contrast: 0.8789743000632162
    mean: 0.4903804858531162
    tint: [0.8626035949952959, 0.9000831424556127, 1.186776722698131]
    octaves: 4
  m1:
    kind: blobs
    seed: 1188626512
    size: 256
    scale: 1.7946003401212716
    contrast: 0.8774316717248135
    mean: 0.5366537688323488
    tint: [0.8774347938270624, 0.9725381529413233, 1.0022741294789768]
    octaves: 3
  m2:
    kind: blobs
    seed: 2083627519
    size: 256
    scale: 1.7006013278314227
    contrast: 0.8202291890718536
    mean: 0.5042352939798542
    tint: [0.7719710039806917, 0.7678401393867981, 1.0074444101356852]
    octaves: 3
  m3:
    kind: stripes
    seed: 793573184
    size: 256
    scale: 0.6044810904624911
    contrast: 0.8905167054306109
    mean: 0.39633832431843197
    tint: [0.8462010719926554, 1.0960160604409195, 0.8503033619934977]
    octaves: 3
  m4:
    kind: blobs
    seed: 693715271
    size: 256
    scale: 0.7802396748845423
    contrast: 0.8857183363366765
    mean: 0.4638338514650937
    tint: [1.0490920336036065, 0.7796258211727518, 0.9438159005553644]
    octaves: 3
  m5:
    kind: speckle
    seed: 16301541
    size: 256
    scale: 0.9605040977748844
    contrast: 0.9059269591523265
    mean: 0.5486644215015362
    tint: [0.7983520469658728, 1.2339140255244108, 0.8575020186779401]
    octaves: 4
  m6:
    kind: stripes
    seed: 81727400
    size: 256
    scale: 1.6514625697311254
    contrast: 0.7637055758849336
    mean: 0.5142905597641205
    tint: [0.93814391806496, 0.9554776410785649, 0.8697446063409224]
    octaves: 3
  m7:
    kind: blobs
    seed: 124640146
    size: 256
    scale: 1.4204212480074525
    contrast: 0.7243948219582292
    mean: 0.505729545948797
    tint: [1.01187005395524, 1.1864046042823873, 0.9221053334980132]
    octaves: 3
  m8:
    kind: mix
    seed: 1595815399
    size: 256
    scale: 0.7641168618510978
    contrast: 0.7466162778196148
    mean: 0.5945768833985137
    tint: [1.2167096961537143, 0.7525894329077161, 1.126488751798877]
    octaves: 4
  m9:
    kind: checker
    seed: 191779827
    size: 256
    scale: 1.1333738515765361
    contrast: 0.9431381628082063
    mean: 0.5046568007318812
    tint: [1.0366663588055605, 0.9200340337104199, 0.8857623099043926]
    octaves: 4
  m10:
    kind: blobs
    seed: 2042124225
    size: 256
    scale: 0.9011990959977099
    contrast: 0.882113701541738
    mean: 0.552941359999578
    tint: [0.7843576760609308, 0.9649984309505815, 1.0097574099389295]
    octaves: 2
  m11:
    kind: checker
    seed: 1621403674
    size: 256
    scale: 1.3537210258378884
    contrast: 0.8223291643648996
    mean: 0.40516681895290735
    tint: [1.0796375033045316, 0.903329745444436, 1.2306754223682286]
    octaves: 3
  m12:
    kind: mix
    seed: 1123787111
    size: 256
    scale: 1.6987625221208789
    contrast: 0.6163282832838605
    mean: 0.35908665017948055
    tint: [1.2066774307655228, 1.151018288998642, 1.1888456833247667]
    octaves: 3
  m13:
    kind: pink
    seed: 45258979
    size: 256
    scale: 0.972684236463834
    contrast: 0.9284194504026149
    mean: 0.5115189139631734
    tint: [1.0451939339174259, 0.8330055765236085, 1.0889368542836548]
    octaves: 3
  m14:
    kind: pink
    seed: 242057896
    size: 256
    scale: 1.3519341831937455
    contrast: 0.8791103613782166
    mean: 0.44411644160067315
    tint: [0.7753548229830306, 0.9193300416901092, 0.9090015989311411]
    octaves: 3
  m15:
    kind: blobs
    seed: 1959834634
    size: 256
    scale: 1.5642152389563941
    contrast: 0.7145088727764295
    mean: 0.5666141998779661
    tint: [0.7981228388140218, 1.0805957305074747, 1.0659773623397593]
    octaves: 4
  m16:
    kind: stripes
    seed: 1783597981
    size: 256
    scale: 1.052224537690539
    contrast: 0.7301033834710464
    mean: 0.5118564976842304
    tint: [0.9402923817502713, 0.8168605944192613, 1.0812231108071269]
    octaves: 2
materials:
  m0: {texture: m0, texture_size_m: 1.134110734520928, specular: 0.05, shininess: 0.1}
  m1: {texture: m1, texture_size_m: 1.3229630473533984, specular: 0.05, shininess: 0.1}
  m2: {texture: m2, texture_size_m: 1.7453101530902564, specular: 0.05, shininess: 0.1}
  m3: {texture: m3, texture_size_m: 0.91623250778658, specular: 0.05, shininess: 0.1}
  m4: {texture: m4, texture_size_m: 0.5539950158063662, specular: 0.05, shininess: 0.1}
  m5: {texture: m5, texture_size_m: 0.27896948948498346, specular: 0.05, shininess: 0.1}
  m6: {texture: m6, texture_size_m: 0.6507949519129568, specular: 0.05, shininess: 0.1}
  m7: {texture: m7, texture_size_m: 0.6591484299671136, specular: 0.05, shininess: 0.1}
  m8: {texture: m8, texture_size_m: 0.3099898327792274, specular: 0.05, shininess: 0.1}
  m9: {texture: m9, texture_size_m: 0.5126996774157344, specular: 0.05, shininess: 0.1}
  m10: {texture: m10, texture_size_m: 0.5777733097041222, specular: 0.05, shininess: 0.1}
  m11: {texture: m11, texture_size_m: 0.23711925089382452, specular: 0.05, shininess: 0.1}
  m12: {texture: m12, texture_size_m: 0.47693807456671944, specular: 0.05, shininess: 0.1}
  m13: {texture: m13, texture_size_m: 0.7606182571282081, specular: 0.05, shininess: 0.1}
  m14: {texture: m14, texture_size_m: 0.678276147707678, specular: 0.05, shininess: 0.1}
  m15: {texture: m15, texture_size_m: 0.7203640325434137, specular: 0.05, shininess: 0.1}
  m16: {texture: m16, texture_size_m: 0.3484457549700626, specular: 0.05, shininess: 0.1}
objects:
- name: floor
  shape: box
  size: [6.450190933209334, 6.045820701454363, 0.1]
  pos: [0.0, 0.0, -0.05]
  euler_deg: [0.0, 0.0, 0.0]
  material: m0
  seed: 650757181
  motion: {kind: static}
- name: wall_n
  shape: box
  size: [6.250190933209334, 0.1, 2.9102742760980775]
  pos: [0.0, 2.9729103507271812, 1.4551371380490388]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 2123775745
  motion: {kind: static}
- name: wall_s
  shape: box
  size: [6.250190933209334, 0.1, 2.9102742760980775]
  pos: [0.0, -2.9729103507271812, 1.4551371380490388]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 1814811280
  motion: {kind: static}
- name: wall_e
  shape: box
  size: [0.1, 5.845820701454363, 2.9102742760980775]
  pos: [3.1750954666046667, 0.0, 1.4551371380490388]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 344052722
  motion: {kind: static}
- name: wall_w
  shape: box
  size: [0.1, 5.845820701454363, 2.9102742760980775]
  pos: [-3.1750954666046667, 0.0, 1.4551371380490388]
  euler_deg: [0.0, 0.0, 0.0]
  material: m1
  seed: 1841358262
  motion: {kind: static}
- name: ceiling
  shape: box
  size: [6.250190933209334, 5.845820701454363, 0.1]
  pos: [0.0, 0.0, 2.9602742760980774]
  euler_deg: [0.0, 0.0, 0.0]
  material: m2
  seed: 814704260
  motion: {kind: static}
- name: desk0_top
  shape: box
  size: [1.4, 0.7, 0.04]
  pos: [-2.0749686061778694, 2.4729103507271812, 0.73]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 574665130
  motion: {kind: static}
- name: desk0_leg0
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-2.7249686061778693, 2.1729103507271814, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 399930127
  motion: {kind: static}
- name: desk0_leg1
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-2.7249686061778693, 2.772910350727181, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1094767428
  motion: {kind: static}
- name: desk0_leg2
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-1.4249686061778695, 2.1729103507271814, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 2018102211
  motion: {kind: static}
- name: desk0_leg3
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-1.4249686061778695, 2.772910350727181, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m3
  seed: 1819241301
  motion: {kind: static}
- name: desk0_item1
  shape: hull
  size: [0.20093647999875286, 0.07738416496197867, 0.16281732606153287]
  pos: [-2.066538236319696, 2.615756254688885, 0.8314086630307664]
  euler_deg: [0.0, 0.0, 130.05506124509674]
  material: m4
  seed: 2101845077
  motion: {kind: static}
- name: desk0_item2
  shape: icosphere
  size: [0.17496068822767175, 0.18121935034978312, 0.18852554632442978]
  pos: [-2.440979010437306, 2.452133241821905, 0.8442627731622149]
  euler_deg: [0.0, 0.0, 144.8993873174334]
  material: m5
  seed: 1815944264
  motion: {kind: static}
- name: desk0_item3
  shape: extrusion
  size: [0.23630208010145964, 0.16494203265678012, 0.0943049747052932]
  pos: [-1.6863700503422825, 2.5170560173280085, 0.7971524873526465]
  euler_deg: [0.0, 0.0, 205.08993881057086]
  material: m6
  seed: 691840439
  motion: {kind: static}
- name: desk0_item4
  shape: box
  size: [0.06478740545233447, 0.13071520178738877, 0.06576655593298121]
  pos: [-2.510192628230567, 2.6850470682705887, 0.7828832779664906]
  euler_deg: [0.0, 0.0, 154.15928870021327]
  material: m7
  seed: 1694640501
  motion: {kind: static}
- name: desk1_top
  shape: box
  size: [1.4, 0.7, 0.04]
  pos: [-1.4830519419726387, -2.4729103507271812, 0.73]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 1860098430
  motion: {kind: static}
- name: desk1_leg0
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-2.1330519419726386, -2.772910350727181, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 1349611756
  motion: {kind: static}
- name: desk1_leg1
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-2.1330519419726386, -2.1729103507271814, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 1042264525
  motion: {kind: static}
- name: desk1_leg2
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-0.8330519419726388, -2.772910350727181, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 1703005338
  motion: {kind: static}
- name: desk1_leg3
  shape: box
  size: [0.05, 0.05, 0.71]
  pos: [-0.8330519419726388, -2.1729103507271814, 0.355]
  euler_deg: [0.0, 0.0, 0.0]
  material: m8
  seed: 2044862115
  motion: {kind: static}
- name: desk1_item1
  shape: icosphere
  size: [0.19791138990470655, 0.10302046171245738, 0.09771901811860784]
  pos: [-1.6304479143427943, -2.5937360948733454, 0.7988595090593039]
  euler_deg: [0.0, 0.0, 341.3246621078933]
  material: m9
  seed: 1930450325
  motion: {kind: static}
- name: desk1_item2
  shape: extrusion
  size: [0.2011258094608575, 0.17032404413203628, 0.1410634057288891]
  pos: [-1.0910814803328472, -2.5026364556827656, 0.8205317028644445]
  euler_deg: [0.0, 0.0, 332.1934474206483]
  material: m10
  seed: 1539930253
  motion: {kind: static}
- name: desk1_item3
  shape: extrusion
  size: [0.10045255704531444, 0.23393823545354256, 0.21963207526009404]
  pos: [-1.8882455265961062, -2.4370643934780882, 0.859816037630047]
  euler_deg: [0.0, 0.0, 214.08655337578028]
  material: m11
  seed: 1455149269
  motion: {kind: static}
- name: cabinet0
  shape: box
  size: [0.5528060176876937, 1.289133072975063, 1.7029881739022716]
  pos: [2.84869245776082, -1.6422624197884315, 0.8514940869511358]
  euler_deg: [0.0, 0.0, 0.0]
  material: m12
  seed: 43412613
  motion: {kind: static}
- name: cabinet1
  shape: box
  size: [0.4497139546417966, 0.91250200061358, 1.5237614002239352]
  pos: [-2.9002384892837685, -1.9573834598054687, 0.7618807001119676]
  euler_deg: [0.0, 0.0, 0.0]
  material: m13
  seed: 1742870676
  motion: {kind: static}
- name: floor_item1
  shape: hull
  size: [0.19781317002122434, 0.29359868706445147, 0.15992160461475]
  pos: [1.2960018151324104, 1.7905042663466295, 0.079960802307375]
  euler_deg: [0.0, 0.0, 307.4432656830643]
  material: m14
  seed: 1852868723
  motion: {kind: static}
- name: floor_item2
  shape: icosphere
  size: [0.1822844853685812, 0.3417147891845388, 0.3706551799754796]
  pos: [-1.290453209258898, 0.28414645853231457, 0.1853275899877398]
  euler_deg: [0.0, 0.0, 219.36033269733593]
  material: m15
  seed: 1000635699
  motion: {kind: static}
- name: floor_item3
  shape: extrusion
  size: [0.3862011324517102, 0.24482990606314192, 0.21319363759607668]
  pos: [-0.18235005767977053, 0.5957270288549892, 0.10659681879803834]
  euler_deg: [0.0, 0.0, 36.39562842767716]
  material: m16
  seed: 461833065
  motion: {kind: static}
physics:
  timestep: 0.001
  gravity: [0.0, 0.0, -9.81]
