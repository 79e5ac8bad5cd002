import { describe, expect, it } from 'vitest';
import { FeatureFileBuilder } from '../src/features/FeatureFileBuilder.js';
import { PickSession, arcLengths, vertexAtSameArcLength } from '../src/features/PickSession.js';
import { namedElements } from '../src/app/namedElements.js';

describe( 'FeatureFileBuilder', () => {

	it( 'builds the feature file of issue 3', () => {

		const net = new FeatureFileBuilder();
		expect( net.addFeature( 12, 40 ) ).toBe( 0 );
		expect( net.addFeature( [ 0.1, 0.9, 0.0 ], [ 0.0, 1.2, 0.1 ] ) ).toBe( 1 );
		for ( let i = 2; i < 8; i ++ ) net.addFeature( 100 + i, 200 + i );
		net.addChain( 0, 1 );
		net.addMultichain( [ 1, 2, 3 ] );
		net.addLoop( [ 4, 5, 6, 7 ] );
		expect( net.toJSON() ).toEqual( {
			features: [ { a: 12, b: 40 }, { a: [ 0.1, 0.9, 0.0 ], b: [ 0.0, 1.2, 0.1 ] }, ...[ 2, 3, 4, 5, 6, 7 ].map( ( i ) => ( { a: 100 + i, b: 200 + i } ) ) ],
			chains: [ [ 0, 1 ] ],
			multichains: [ [ 1, 2, 3 ] ],
			loops: [ [ 4, 5, 6, 7 ] ],
			options: {},
		} );
		expect( net.edges().map( ( e ) => [ e.from, e.to ] ) ).toEqual( [ [ 0, 1 ], [ 1, 2 ], [ 2, 3 ], [ 4, 5 ], [ 5, 6 ], [ 6, 7 ], [ 7, 4 ] ] );

	} );

	it( 'round-trips through JSON text', () => {

		const net = new FeatureFileBuilder();
		[ [ 1, 2 ], [ 3, 4 ], [ 5, 6 ] ].forEach( ( [ a, b ] ) => net.addFeature( a, b ) );
		net.addLoop( [ 0, 1, 2 ] ).setTrajectory( 1, { tangent_a: [ 1, 0, 0 ], tangent_b: [ 0, 1, 0 ], start: 0.1, end: 0.9 } ).setOption( 'routing', 'sequential' );
		const text = JSON.stringify( net.toJSON() );
		const again = new FeatureFileBuilder().parse( text );
		expect( again.toJSON() ).toEqual( net.toJSON() );
		expect( again.toJSON().trajectories ).toEqual( [ { feature: 1, tangent_a: [ 1, 0, 0 ], tangent_b: [ 0, 1, 0 ], start: 0.1, end: 0.9 } ] );

	} );

	it( 'pairs only sets complete_net', () => {

		const net = new FeatureFileBuilder().setCompleteNet( true );
		net.addFeature( 0, 0 );
		expect( net.toJSON().options ).toEqual( { complete_net: true } );
		net.setCompleteNet( false );
		expect( net.toJSON().options ).toEqual( {} );

	} );

	it( 'names the field path of every bad input', () => {

		const load = ( json ) => () => new FeatureFileBuilder().fromJSON( json );
		const two = [ { a: 0, b: 0 }, { a: 1, b: 1 } ];
		expect( load( { features: two, chains: [ [ 0, 1 ], [ 1, 2 ] ] } ) ).toThrow( 'FeatureFileBuilder: chains[1][1] = 2 is not a feature index (0..1)' );
		expect( load( { features: two, chains: [ [ 1, 1 ] ] } ) ).toThrow( 'chains[0][1]: a chain from feature 1 to itself' );
		expect( load( { features: two, colour: 1 } ) ).toThrow( 'unknown field "colour"' );
		expect( load( { features: [ { a: 0, b: 0 }, { a: 0, b: 1 } ] } ) ).toThrow( 'features[1]: vertex 0 on A is already feature 0' );
		expect( load( { features: [ { a: - 1, b: 0 } ] } ) ).toThrow( 'features[0].a must be a vertex id or [x, y, z]' );
		expect( load( { features: [ { a: 0, b: [ 1, 2 ] } ] } ) ).toThrow( 'features[0].b must be a vertex id or [x, y, z]' );
		expect( load( { features: two, loops: [ [ 0, 1 ] ] } ) ).toThrow( 'loops[0] must be an array of at least 3 feature indices' );
		expect( load( { features: two, trajectories: [ { feature: 5 } ] } ) ).toThrow( 'trajectories[0].feature = 5 is not a feature index' );
		expect( load( { features: two, trajectories: [ { feature: 0, start: 0.8, end: 0.2 } ] } ) ).toThrow( /trajectories\[0\].*start < end/ );
		expect( load( { features: two, options: { routing: 'random' } } ) ).toThrow( 'options.routing must be one of consistent, sequential' );
		expect( () => new FeatureFileBuilder().parse( '{nope' ) ).toThrow( /FeatureFileBuilder: not JSON/ );

	} );

	it( 'removes a chain from wherever it is stored', () => {

		const net = new FeatureFileBuilder();
		for ( let i = 0; i < 6; i ++ ) net.addFeature( i, i );
		net.addMultichain( [ 0, 1, 2, 3 ] ).addLoop( [ 3, 4, 5 ] );
		net.removeChain( 2, 1 );
		expect( net.chains ).toEqual( [ [ 0, 1 ], [ 2, 3 ] ] );
		net.removeChain( 4, 5 );
		expect( net.loops ).toEqual( [] );
		expect( net.multichains ).toEqual( [ [ 5, 3, 4 ] ] );
		expect( () => net.removeChain( 0, 5 ) ).toThrow( 'no chain joins features 0 and 5' );

	} );

	it( 'splits a chain at a new feature in every storage', () => {

		const net = new FeatureFileBuilder();
		for ( let i = 0; i < 5; i ++ ) net.addFeature( i, i );
		net.addChain( 0, 1 ).addLoop( [ 2, 3, 4 ] );
		expect( net.splitChain( 1, 0, 50, 60 ) ).toBe( 5 );
		expect( net.chains ).toEqual( [ [ 0, 5 ], [ 5, 1 ] ] );
		expect( net.splitChain( 4, 2, 51, 61 ) ).toBe( 6 );
		expect( net.loops ).toEqual( [ [ 2, 3, 4, 6 ] ] );
		expect( net.features[ 6 ] ).toEqual( { a: 51, b: 61 } );

	} );

	it( 'deletes a feature with its chains and renumbers', () => {

		const net = new FeatureFileBuilder();
		for ( let i = 0; i < 5; i ++ ) net.addFeature( i * 10, i * 10 );
		net.addChain( 0, 4 ).addMultichain( [ 0, 1, 2, 3 ] ).setTrajectory( 3, { tangent_a: [ 0, 0, 1 ] } );
		net.deleteFeature( 1 );
		expect( net.features.map( ( f ) => f.a ) ).toEqual( [ 0, 20, 30, 40 ] );
		expect( net.toJSON().chains ).toEqual( [ [ 0, 3 ], [ 1, 2 ] ] );
		expect( net.toJSON().trajectories ).toEqual( [ { feature: 2, tangent_a: [ 0, 0, 1 ] } ] );
		net.moveFeature( 0, 'b', 99 );
		expect( net.features[ 0 ] ).toEqual( { a: 0, b: 99 } );
		expect( () => net.moveFeature( 0, 'a', 20 ) ).toThrow( 'vertex 20 on A is already feature 1' );

	} );

} );

describe( 'PickSession', () => {

	it( 'single mode: two pairs make a chain; clicking a feature reuses it', () => {

		const net = new FeatureFileBuilder();
		const s = new PickSession( net );
		expect( s.pick( 'a', 10 ) ).toBe( null );
		expect( s.pending ).toEqual( { side: 'a', vertex: 10 } );
		s.pick( 'b', 20 );
		expect( net.features ).toEqual( [ { a: 10, b: 20 } ] );
		s.pick( 'b', 21 );
		s.pick( 'a', 11 );
		expect( net.chains ).toEqual( [ [ 0, 1 ] ] );
		s.pick( 'a', 10 ); // existing feature 0
		s.pick( 'a', 12 );
		s.pick( 'b', 22 );
		expect( net.chains ).toEqual( [ [ 0, 1 ], [ 0, 2 ] ] );

	} );

	it( 'multi-chain and loop modes', () => {

		const net = new FeatureFileBuilder();
		const s = new PickSession( net ).setMode( 'multi' );
		for ( let i = 0; i < 3; i ++ ) {

			s.pick( 'a', i );
			s.pick( 'b', i );

		}

		expect( s.allEdges().map( ( e ) => [ e.from, e.to ] ) ).toEqual( [ [ 0, 1 ], [ 1, 2 ] ] );
		s.finish();
		expect( net.multichains ).toEqual( [ [ 0, 1, 2 ] ] );
		s.setMode( 'loop' );
		for ( let i = 3; i < 6; i ++ ) {

			s.pick( 'a', i );
			s.pick( 'b', i );

		}

		s.pick( 'a', 3 ); // back to the first: closes
		expect( net.loops ).toEqual( [ [ 3, 4, 5 ] ] );

	} );

	it( 'edit tools', () => {

		const net = new FeatureFileBuilder();
		net.addFeature( 0, 100 );
		net.addFeature( 9, 109 );
		net.addChain( 0, 1 );
		const s = new PickSession( net ).setTool( 'split-chain' );
		const path = { vertices: [ 0, 3, 5, 9 ], points: [ [ 0, 0, 0 ], [ 1, 0, 0 ], [ 2, 0, 0 ], [ 3, 0, 0 ] ] };
		const other = { vertices: [ 100, 101, 102, 103, 104, 109 ], points: [ [ 0, 0, 0 ], [ 1, 0, 0 ], [ 2, 0, 0 ], [ 3, 0, 0 ], [ 4, 0, 0 ], [ 5, 0, 0 ] ] };
		s.pick( 'a', 5, { from: 0, to: 1, index: 2, path, otherPath: other } );
		// 2/3 of the way on A -> 2/3 of 5 on B is nearest to vertex 103 (3/5)
		expect( net.features[ 2 ] ).toEqual( { a: 5, b: 103 } );
		expect( net.chains ).toEqual( [ [ 0, 2 ], [ 2, 1 ] ] );
		s.setTool( 'remove-chain' ).pick( 'a', 3, { from: 0, to: 2 } );
		expect( net.chains ).toEqual( [ [ 2, 1 ] ] );
		s.setTool( 'move-feature' );
		s.pick( 'b', 109 );
		s.pick( 'b', 108 );
		expect( net.features[ 1 ] ).toEqual( { a: 9, b: 108 } );
		s.setTool( 'delete-feature' ).pick( 'a', 5 );
		expect( net.features ).toEqual( [ { a: 0, b: 100 }, { a: 9, b: 108 } ] );
		expect( net.chains ).toEqual( [] );

	} );

	it( 'arc lengths', () => {

		expect( arcLengths( [ [ 0, 0, 0 ], [ 3, 4, 0 ], [ 3, 4, 5 ] ] ) ).toEqual( [ 0, 0.5, 1 ] );
		const single = { vertices: [ 1, 2 ], points: [ [ 0, 0, 0 ], [ 1, 0, 0 ] ] };
		expect( () => vertexAtSameArcLength( single, 0, single ) ).toThrow( /single edge/ );

	} );

} );

describe( 'error highlighting', () => {

	it( 'finds the feature or patch an error names', () => {

		expect( namedElements( { message: 'x', details: { feature: 3 } } ) ).toEqual( { feature: 3, patch: - 1 } );
		expect( namedElements( { message: 'patch 4 is not a disk (2 boundary loops)' } ) ).toEqual( { feature: - 1, patch: 4 } );
		expect( namedElements( { message: 'cyclic order differs at feature 7: A [1, 2, 3] vs B [1, 3, 2]' } ) ).toEqual( { feature: 7, patch: - 1 } );
		expect( namedElements( { message: 'features[2].a out of range' } ) ).toEqual( { feature: 2, patch: - 1 } );

	} );

} );
