<!DOCTYPE PickedPoints>
<PickedPoints>
 <DocumentData>
  <DataFileName name="scan.obj"/>
 </DocumentData>
 <point x="0" y="0" z="0" active="1" name="0"/>
 <point x="10.5" y="-1" z="0.25" active="1" name="1"/>
 <point x="21" y="-2" z="0.5" active="1" name="2"/>
 <point x="31.5" y="-3" z="0.75" active="1" name="3"/>
 <point x="42" y="-4" z="1" active="1" name="4"/>
 <point x="52.5" y="-5" z="1.25" active="1" name="5"/>
 <point x="63" y="-6" z="1.5" active="1" name="6"/>
</PickedPoints>
