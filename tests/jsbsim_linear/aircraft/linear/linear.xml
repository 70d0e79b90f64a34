<?xml version="1.0"?>
<!-- A glider whose aerodynamics are linear stability derivatives, written for
     tests/test_identify.py: jaxaero.identify must recover these numbers from a JSBSim flight.
     Conventions as jaxaero.aircraft.LinearAero: LIFT, DRAG, SIDE are C_L, C_D, C_Y in the
     wind axes (JSBSim: F_wind = (-D, SIDE, -L), rotated to body axes with the same
     alpha/beta matrix as DESIGN.md section 2), ROLL, PITCH, YAW body-axis moments about the
     c.g. (AERORP = CG, so no transfer); rates made non-dimensional with b/2V (bi2vel) and
     c/2V (ci2vel); surfaces in rad, positive elevator and right aileron (the aileron
     input; the left one is set to its negative) trailing edge down
     (nose-down, roll-left moments), positive rudder yaws left. The values are repeated in
     tests/test_identify.py (JSBSIM_COEFFICIENTS). Mass, inertia and geometry are in SI
     units (JSBSim converts them). No engine: it glides. -->
<fdm_config name="linear" version="2.0" release="ALPHA">
  <fileheader>
    <author>jaxaero tests</author>
    <description>Linear-derivative glider for the identification cross-check</description>
  </fileheader>
  <metrics>
    <wingarea unit="M2">10.7</wingarea>
    <wingspan unit="M">8.0</wingspan>
    <chord unit="M">1.34</chord>
    <location name="AERORP" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="M"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </metrics>
  <mass_balance>
    <ixx unit="KG*M2">560</ixx>
    <iyy unit="KG*M2">1050</iyy>
    <izz unit="KG*M2">1300</izz>
    <ixy unit="KG*M2">0</ixy>
    <ixz unit="KG*M2">0</ixz>
    <iyz unit="KG*M2">0</iyz>
    <emptywt unit="KG">850</emptywt>
    <location name="CG" unit="M"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>
  <ground_reactions>
    <contact type="BOGEY" name="SKID">
      <location unit="M"><x>0</x><y>0</y><z>-1</z></location>
      <static_friction>0.8</static_friction>
      <dynamic_friction>0.5</dynamic_friction>
      <rolling_friction>0.02</rolling_friction>
      <spring_coeff unit="LBS/FT">20000</spring_coeff>
      <damping_coeff unit="LBS/FT/SEC">2000</damping_coeff>
      <max_steer unit="DEG">0</max_steer>
      <brake_group>NONE</brake_group>
      <retractable>0</retractable>
    </contact>
  </ground_reactions>
  <aerodynamics>
    <axis name="LIFT">
      <function name="aero/force-or-moment/lift">
        <description>C_L = CL0 + CL_alpha alpha + CL_q c q/2V + CL_de de</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <value>0.1</value>
            <product>
              <value>4.8</value>
              <property>aero/alpha-rad</property>
            </product>
            <product>
              <value>4.0</value>
              <property>velocities/q-aero-rad_sec</property>
              <property>aero/ci2vel</property>
            </product>
            <product>
              <value>0.4</value>
              <property>fcs/elevator-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="DRAG">
      <function name="aero/force-or-moment/drag">
        <description>C_D = CD0 + CD_k C_L^2 (C_L as in LIFT)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <value>0.03</value>
            <product>
              <value>0.06</value>
              <pow>
                <sum>
                <value>0.1</value>
                <product>
                  <value>4.8</value>
                  <property>aero/alpha-rad</property>
                </product>
                <product>
                  <value>4.0</value>
                  <property>velocities/q-aero-rad_sec</property>
                  <property>aero/ci2vel</property>
                </product>
                <product>
                  <value>0.4</value>
                  <property>fcs/elevator-pos-rad</property>
                </product>
                </sum>
                <value>2</value>
              </pow>
            </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="SIDE">
      <function name="aero/force-or-moment/side">
        <description>C_Y = CY_beta beta + CY_p b p/2V + CY_r b r/2V + CY_dr dr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product>
              <value>-0.35</value>
              <property>aero/beta-rad</property>
            </product>
            <product>
              <value>-0.04</value>
              <property>velocities/p-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>0.2</value>
              <property>velocities/r-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>0.18</value>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="ROLL">
      <function name="aero/force-or-moment/roll">
        <description>C_l = Cl_beta beta + Cl_p p^ + Cl_r r^ + Cl_da da + Cl_dr dr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product>
              <value>-0.06</value>
              <property>aero/beta-rad</property>
            </product>
            <product>
              <value>-0.45</value>
              <property>velocities/p-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>0.1</value>
              <property>velocities/r-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>-0.25</value>
              <property>fcs/right-aileron-pos-rad</property>
            </product>
            <product>
              <value>0.015</value>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="PITCH">
      <function name="aero/force-or-moment/pitch">
        <description>C_m = Cm0 + Cm_alpha alpha + Cm_q q^ + Cm_de de</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <value>0.02</value>
            <product>
              <value>-0.6</value>
              <property>aero/alpha-rad</property>
            </product>
            <product>
              <value>-12.0</value>
              <property>velocities/q-aero-rad_sec</property>
              <property>aero/ci2vel</property>
            </product>
            <product>
              <value>-1.2</value>
              <property>fcs/elevator-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="YAW">
      <function name="aero/force-or-moment/yaw">
        <description>C_n = Cn_beta beta + Cn_p p^ + Cn_r r^ + Cn_da da + Cn_dr dr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product>
              <value>0.07</value>
              <property>aero/beta-rad</property>
            </product>
            <product>
              <value>-0.03</value>
              <property>velocities/p-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>-0.11</value>
              <property>velocities/r-aero-rad_sec</property>
              <property>aero/bi2vel</property>
            </product>
            <product>
              <value>-0.01</value>
              <property>fcs/right-aileron-pos-rad</property>
            </product>
            <product>
              <value>-0.07</value>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
