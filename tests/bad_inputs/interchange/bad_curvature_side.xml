<?xml version="1.0" encoding="UTF-8"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2" date="2026-12-14" time="11:30:41">
  <Units>
    <Metric linearUnit="meter" areaUnit="squareMeter" volumeUnit="cubicMeter" angularUnit="radians" directionUnit="radians" />
  </Units>
  <Application name="atn-viz" version="0.1.0" />
  <Alignments>
    <Alignment name="A1" length="140.0" staStart="0.0">
      <CoordGeom>
        <Line length="50.0" staStart="0.0">
          <Start>0.0 0.0</Start>
          <End>0.0 50.0</End>
        </Line>
        <Spiral length="20.0" staStart="50.0" rot="ccw" radiusStart="INF" radiusEnd="50.0" spiType="clothoid">
          <Start>0.0 50.0</Start>
          <PI>0.0 63.3613772466803</PI>
          <End>1.3295286546238998 69.92014801147067</End>
        </Spiral>
        <Curve length="30.0" staStart="70.0" rot="ccw" radius="50.0" crvType="arc">
          <Start>1.3295286546238998 69.92014801147067</Start>
          <Center>50.33285754668598 59.98668147171761</Center>
          <End>15.497522079327709 95.85448601669376</End>
        </Curve>
        <Line length="40.0" staStart="100.0">
          <Start>15.497522079327709 95.85448601669376</Start>
          <End>44.19176571530862 123.72275439058038</End>
        </Line>
      </CoordGeom>
      <Profile>
        <ProfAlign name="A1">
          <PVI>0.0 5.0</PVI>
          <ParaCurve length="20.0">70.0 7.0</ParaCurve>
          <PVI>140.0 7.0</PVI>
        </ProfAlign>
      </Profile>
      <Cant name="A1" gauge="1.0">
        <CantStation station="50.0" appliedCant="0.0" curvature="up" transitionType="cosine" />
        <CantStation station="70.0" appliedCant="0.0697564737441253" curvature="ccw" transitionType="cosine" />
      </Cant>
      <Feature name="atn-viz">
        <Property label="closed" value="false" />
        <Property label="frame" value="vertical" />
      </Feature>
    </Alignment>
  </Alignments>
</LandXML>
